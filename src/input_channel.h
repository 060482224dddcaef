#pragma once
#include <array>
#include <vector>

#include "src/transfer_function.h"

namespace adaptune {

/// Table 2: u_cmd -> [pure delay tau] -> structural filter -> computer delay -> actuator -> eta.
struct InputChannelParams {
  TransferFunction actuator{{5.0, 19800.0}, {1.0, 81.0, 3564.0, 19800.0}};
  TransferFunction computer_delay{{5.21e-5, -0.013, 1.0}, {5.21e-5, 0.013, 1.0}};
  TransferFunction structural_filter{{1.0}, {1.0}};
  double tau = 0.0;  // s, unmodelled pure delay, used only to measure the time-delay margin
};

InputChannelParams ReadInputChannel(JsonReader r);
Json ToJson(const InputChannelParams& p);

/// Maximum total order of the modelled input channel.
inline constexpr int kMaxChannelOrder = 16;

/// The modelled (LTI) part of the input channel as a series of companion-form blocks in the
/// order filter -> Pade -> actuator (plus an optional prefilter in front). Stateless: the states
/// live in the caller's vector. The chain must be strictly proper so that eta does not depend
/// on u_cmd instantaneously (no algebraic loop through the controller).
class InputChannel {
 public:
  InputChannel() = default;
  /// @param blocks transfer functions in signal order.
  /// @throws ConfigError if the chain is not strictly proper or too large.
  explicit InputChannel(const std::vector<TransferFunction>& blocks);
  static InputChannel FromParams(const InputChannelParams& p);

  int order() const { return order_; }
  /// eta from the states alone (valid because the chain is strictly proper).
  double Output(const double* x) const;
  /// State derivatives for input u; returns d(eta)/dt.
  double Derivatives(const double* x, double u, double* dx) const;
  /// The chain as one state-space model (for analysis).
  StateSpace ToStateSpace() const;
  const std::vector<TransferFunction>& transfer_functions() const { return tfs_; }

 private:
  std::array<CompanionBlock, 4> blocks_{};
  std::array<int, 4> offset_{};
  int count_ = 0;
  int order_ = 0;
  std::vector<TransferFunction> tfs_;
};

/// Record of u_cmd at step boundaries for the pure delay: the delayed input at time t is the
/// linear interpolation at t - tau (0 before the run starts, the newest sample past it).
class DelayLine {
 public:
  DelayLine(double tau, double dt, int expected_steps);
  bool active() const { return tau_ > 0.0; }
  void Push(double u) { samples_.push_back(u); }
  /// Delayed value at time (step + fraction) * dt.
  double At(int step, double fraction) const;

 private:
  double tau_;
  double tau_steps_;
  std::vector<double> samples_;
};

}  // namespace adaptune
