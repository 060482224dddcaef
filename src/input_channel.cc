#include "adaptune/src/input_channel.h"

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

namespace {

std::vector<double> Multiply(const std::vector<double>& p, const std::vector<double>& q) {
  std::vector<double> r(p.size() + q.size() - 1, 0.0);
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = 0; j < q.size(); ++j) r[i + j] += p[i] * q[j];
  return r;
}

}  // namespace

InputChannel::InputChannel(const std::vector<TransferFunction>& tfs) : tfs_(tfs) {
  combined_ = TransferFunction{{1.0}, {1.0}};
  for (const auto& tf : tfs) {
    combined_.num = Multiply(combined_.num, tf.num);
    combined_.den = Multiply(combined_.den, tf.den);
  }
  const StateSpace ss = adaptune::ToStateSpace(combined_);
  order_ = ss.states();
  RequireThat(order_ <= kMaxChannelOrder, "input",
              "input channel order " + std::to_string(order_) + " exceeds " +
                  std::to_string(kMaxChannelOrder));
  RequireThat(ss.D(0, 0) == 0.0, "input", "the input channel must be strictly proper");
  for (int i = 0; i < order_; ++i) {
    a_[i] = -ss.A(order_ - 1, i);
    c_[i] = ss.C(0, i);
  }
  // The companion realisation must reproduce the chain: compare frequency responses from well
  // below to well above the channel's bandwidth.
  const StateSpace chain = ToStateSpace();
  for (double w = 1e-2; w <= 1e4; w *= 3.0) {
    const std::complex<double> want = chain.At(w)(0);
    const std::complex<double> got = ss.At(w)(0);
    RequireThat(std::abs(got - want) <= 1e-9 * std::abs(want) + 1e-14, "input",
                "the input channel is too ill-conditioned to simulate as one companion form "
                "(relative error " +
                    FormatNumber(std::abs(got - want) / std::abs(want)) + " at " + FormatNumber(w) +
                    " rad/s)");
  }
}

InputChannel InputChannel::FromParams(const InputChannelParams& p) {
  return InputChannel({p.structural_filter, p.computer_delay, p.actuator});
}

StateSpace InputChannel::ToStateSpace() const {
  StateSpace ss = adaptune::ToStateSpace(TransferFunction{{1.0}, {1.0}});
  for (const auto& tf : tfs_) ss = Series(ss, adaptune::ToStateSpace(tf));
  return ss;
}

DelayLine::DelayLine(double tau, double dt, int expected_steps)
    : tau_(tau), tau_steps_(Steps(tau, dt)) {
  if (active()) samples_.reserve(expected_steps + 2);
}

}  // namespace adaptune
