#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "adaptune/src/transfer_function.h"

namespace adaptune {

template <int B>
struct CoreLanes;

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

/// The modelled (LTI) part of the input channel: the series filter -> Pade -> actuator,
/// multiplied out into one transfer function and realised in controllable canonical form,
///   x_i' = x_{i+1} (i < n),  x_n' = u - sum_i a_i x_i,  eta = sum_i c_i x_i,
/// which costs about 3n multiply-adds per evaluation (the channel is evaluated twice per RK4
/// stage for the adaptive loops, so this is the simulator's hot spot). Stateless: the states live
/// in the caller's vector. The chain must be strictly proper so that eta does not depend on u_cmd
/// instantaneously (no algebraic loop through the controller). Construction checks the
/// realisation against the blocks' realisations in series, so a chain too ill-conditioned for
/// one companion form is rejected rather than simulated wrongly; a thread that built a chain
/// which passed does not check the same coefficients again while they are among the last 8 it
/// checked (a margin search builds a loop per delay on one chain).
class InputChannel {
  template <int B>
  friend struct CoreLanes;  // the batched kernel gathers the numbers (src/lanes.h)

 public:
  InputChannel() = default;
  /// @param blocks transfer functions in signal order.
  /// @throws ConfigError if the chain is not strictly proper, too large or ill-conditioned.
  explicit InputChannel(const std::vector<TransferFunction>& blocks);
  static InputChannel FromParams(const InputChannelParams& p);
  /// How many realisation checks construction has run on the calling thread. A test hook: it
  /// stays unchanged when a chain is built again that this thread checked lately.
  static std::uint64_t RealisationChecks();

  int order() const { return order_; }
  /// eta from the states alone (valid because the chain is strictly proper), for a channel known
  /// to have order N (N = 0: the order of this channel, read at run time). The simulator
  /// instantiates its kernel for N = 3..7, so that every loop here is unrolled; the sums are
  /// pairwise, so that their latency grows with log2(N), not N.
  template <int N>
  [[gnu::always_inline]] double Output(const double* x) const {
    if constexpr (N == 0) {
      return OutputDynamic(x);
    } else {
      return PairwiseDot<N>(c_.data(), x);
    }
  }
  /// State derivatives for input u; returns d(eta)/dt. N as for Output.
  template <int N>
  [[gnu::always_inline]] double Derivatives(const double* x, double u, double* dx) const {
    if constexpr (N == 0) {
      return DerivativesDynamic(x, u, dx);
    } else {
      // u enters last: it is the end of the closed loop's critical path.
      const double last = u - PairwiseDot<N>(a_.data(), x);
      double rate = c_[N - 1] * last;
      if constexpr (N > 1) rate += PairwiseDot<N - 1>(c_.data(), x + 1);
      for (int i = 0; i + 1 < N; ++i) dx[i] = x[i + 1];
      dx[N - 1] = last;
      return rate;
    }
  }
  /// The chain as one state-space model (block by block, for analysis).
  StateSpace ToStateSpace() const;
  /// The multiplied-out transfer function that is simulated.
  const TransferFunction& combined() const { return combined_; }
  const std::vector<TransferFunction>& transfer_functions() const { return tfs_; }

 private:
  template <int N>
  [[gnu::always_inline]] static double PairwiseDot(const double* a, const double* x) {
    if constexpr (N == 1) {
      return a[0] * x[0];
    } else {
      constexpr int kHalf = N / 2;
      return PairwiseDot<kHalf>(a, x) + PairwiseDot<N - kHalf>(a + kHalf, x + kHalf);
    }
  }
  double OutputDynamic(const double* x) const {
    double y = 0.0;
    for (int i = 0; i < order_; ++i) y += c_[i] * x[i];
    return y;
  }
  double DerivativesDynamic(const double* x, double u, double* dx) const {
    const int n = order_;
    double last = u;
    double rate = 0.0;
    for (int i = 0; i < n; ++i) last -= a_[i] * x[i];
    for (int i = 0; i + 1 < n; ++i) rate += c_[i] * x[i + 1];
    if (n > 0) rate += c_[n - 1] * last;
    for (int i = 0; i + 1 < n; ++i) dx[i] = x[i + 1];
    if (n > 0) dx[n - 1] = last;
    return rate;
  }

  std::array<double, kMaxChannelOrder> a_{};  // a_[i] multiplies x_{i+1} in x_n'
  std::array<double, kMaxChannelOrder> c_{};
  int order_ = 0;
  TransferFunction combined_;
  std::vector<TransferFunction> tfs_;
};

/// Record of u_cmd at step boundaries for the pure delay: the delayed input at time t is the
/// linear interpolation at t - tau (0 before the run starts, the newest sample past it).
class DelayLine {
 public:
  DelayLine(double tau, double dt, int expected_steps);
  /// Whether a delay of tau is simulated, and its length in steps of dt (what a DelayLine of
  /// them has, for the batched kernel's record of B lanes).
  static bool Active(double tau) { return tau > 0.0; }
  static double Steps(double tau, double dt) { return tau / dt; }
  bool active() const { return Active(tau_); }
  /// tau / dt, the delay in steps.
  double tau_steps() const { return tau_steps_; }
  void Push(double u) { samples_.push_back(u); }
  /// Delayed value at time (step + fraction) * dt.
  double At(int step, double fraction) const {
    const double s = step + fraction - tau_steps_;
    if (s < 0.0) return 0.0;
    const int newest = static_cast<int>(samples_.size()) - 1;
    const double i0 = std::floor(s);
    const int i = static_cast<int>(i0);
    if (i >= newest) return samples_[newest];
    const double w = s - i0;
    return samples_[i] + w * (samples_[i + 1] - samples_[i]);
  }

 private:
  double tau_;
  double tau_steps_;
  std::vector<double> samples_;
};

}  // namespace adaptune
