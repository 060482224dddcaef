#include "adaptune/src/input_channel.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "adaptune/src/remote_batch.h"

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

// The chains this thread checked and passed lately, as the bytes of their coefficients
// (ByteWriter; the newest last), and how many checks it ran.
thread_local std::vector<std::string> passed_chains;
thread_local std::uint64_t realisation_checks = 0;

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
  // below to well above the channel's bandwidth. The check was 89 % of a closed loop's
  // construction (13 frequency responses of two realisations, a complex LU each), and a margin
  // search or a generation builds many loops on one chain: each thread remembers the chains
  // that passed last, by the bits of their coefficients, and checks only a chain it has not.
  // What is built is the same either way; a chain that fails is checked, and throws, each time.
  ByteWriter bytes;
  for (const TransferFunction& tf : tfs) bytes.PutDoubles(tf.num).PutDoubles(tf.den);
  std::string key = bytes.str();
  if (std::find(passed_chains.begin(), passed_chains.end(), key) != passed_chains.end()) return;
  ++realisation_checks;
  const StateSpace chain = ToStateSpace();
  for (double w = 1e-2; w <= 1e4; w *= 3.0) {
    const std::complex<double> want = chain.At(w)(0);
    const std::complex<double> got = ss.At(w)(0);
    RequireThat(std::abs(got - want) <= 1e-9 * std::abs(want) + 1e-14, "input", [&] {
      return "the input channel is too ill-conditioned to simulate as one companion form "
             "(relative error " +
             FormatNumber(std::abs(got - want) / std::abs(want)) + " at " + FormatNumber(w) +
             " rad/s)";
    });
  }
  constexpr size_t kRemembered = 8;
  if (passed_chains.size() == kRemembered) passed_chains.erase(passed_chains.begin());
  passed_chains.push_back(std::move(key));
}

std::uint64_t InputChannel::RealisationChecks() { return realisation_checks; }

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
