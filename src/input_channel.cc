#include "src/input_channel.h"

#include <cmath>

namespace adaptune {

InputChannelParams ReadInputChannel(JsonReader r) {
  InputChannelParams p;
  p.actuator = ReadTransferFunction(r.Object("actuator"));
  p.computer_delay = ReadTransferFunction(r.Object("computer_delay"));
  p.structural_filter = ReadTransferFunction(r.Object("structural_filter"));
  p.tau = r.NonNegative("tau");
  r.Finish();
  // The chain must be strictly proper and small enough for the runtime realisation.
  const double d = (p.actuator.num.size() == p.actuator.den.size() ? 1.0 : 0.0) *
                   (p.computer_delay.num.size() == p.computer_delay.den.size() ? 1.0 : 0.0) *
                   (p.structural_filter.num.size() == p.structural_filter.den.size() ? 1.0 : 0.0);
  RequireThat(d == 0.0, r.path(),
              "the series filter -> computer_delay -> actuator must be strictly proper "
              "(at least one block with numerator degree < denominator degree)");
  const int order = p.actuator.order() + p.computer_delay.order() + p.structural_filter.order();
  RequireThat(
      order <= kMaxChannelOrder, r.path(),
      "total order " + std::to_string(order) + " exceeds " + std::to_string(kMaxChannelOrder));
  return p;
}

Json ToJson(const InputChannelParams& p) {
  return Json{{"actuator", ToJson(p.actuator)},
              {"computer_delay", ToJson(p.computer_delay)},
              {"structural_filter", ToJson(p.structural_filter)},
              {"tau", p.tau}};
}

InputChannel::InputChannel(const std::vector<TransferFunction>& tfs) : tfs_(tfs) {
  RequireThat(tfs.size() <= blocks_.size(), "input", "too many blocks in the input channel");
  double d = 1.0;
  for (const auto& tf : tfs) {
    blocks_[count_] = CompanionBlock(tf);
    offset_[count_] = order_;
    order_ += blocks_[count_].order();
    d *= blocks_[count_].feedthrough();
    ++count_;
  }
  RequireThat(order_ <= kMaxChannelOrder, "input", "input channel order too high");
  RequireThat(d == 0.0, "input", "the input channel must be strictly proper");
}

InputChannel InputChannel::FromParams(const InputChannelParams& p) {
  return InputChannel({p.structural_filter, p.computer_delay, p.actuator});
}

double InputChannel::Output(const double* x) const {
  double y = 0.0;
  for (int i = 0; i < count_; ++i) y = blocks_[i].Output(x + offset_[i], y);
  return y;
}

double InputChannel::Derivatives(const double* x, double u, double* dx) const {
  double y = u;
  double rate = 0.0;
  for (int i = 0; i < count_; ++i) {
    const double* xi = x + offset_[i];
    double* dxi = dx + offset_[i];
    blocks_[i].Derivatives(xi, y, dxi);
    rate = blocks_[i].OutputRate(dxi) + blocks_[i].feedthrough() * rate;
    y = blocks_[i].Output(xi, y);
  }
  return rate;
}

StateSpace InputChannel::ToStateSpace() const {
  StateSpace ss = adaptune::ToStateSpace(TransferFunction{{1.0}, {1.0}});
  for (const auto& tf : tfs_) ss = Series(ss, adaptune::ToStateSpace(tf));
  return ss;
}

DelayLine::DelayLine(double tau, double dt, int expected_steps) : tau_(tau), tau_steps_(tau / dt) {
  if (active()) samples_.reserve(expected_steps + 2);
}

double DelayLine::At(int step, double fraction) const {
  const double s = step + fraction - tau_steps_;
  if (s < 0.0) return 0.0;
  const int newest = static_cast<int>(samples_.size()) - 1;
  const double i0 = std::floor(s);
  const int i = static_cast<int>(i0);
  if (i >= newest) return samples_[newest];
  const double w = s - i0;
  return samples_[i] + w * (samples_[i + 1] - samples_[i]);
}

}  // namespace adaptune
