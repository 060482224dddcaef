#pragma once
// The batched lockstep kernel of Loop<C> (Loop::RunLanes): B runs of one controller type and
// channel order in lanes (src/lanes.h), each lane the single-run kernel's operations
// (src/loop_kernel.h) in the same order on lane vectors. Include this only in a controller's
// *_lanes.cc file, which instantiates Loop<C>::RunLanes for its controller type(s): a
// translation unit of its own, so that the single-run kernel's unit is compiled as before.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "adaptune/src/lanes.h"
#include "adaptune/src/loop_kernel.h"

namespace adaptune {
namespace kernel {

/// Lane j's signals as LoopSignals.
template <int B>
inline LoopSignals LaneSignals(const SignalLanes<B>& s, int j) {
  LoopSignals o;
  o.nz = s.nz[j];
  o.q = s.q[j];
  o.alpha = s.alpha[j];
  o.eI = s.eI[j];
  o.eta = s.eta[j];
  o.eta_rate = s.eta_rate[j];
  o.eta_hat = s.eta_hat[j];
  o.u_bl = s.u_bl[j];
  o.u_c = s.u_c[j];
  o.u_cmd = s.u_cmd[j];
  o.nz_m = s.nz_m[j];
  o.q_m = s.q_m[j];
  o.lambda_hat = s.lambda_hat[j];
  o.theta = Eigen::Vector3d(s.theta[0][j], s.theta[1][j], s.theta[2][j]);
  return o;
}

/// AppendRest for lane j of the batched kernel, out of the step loop as AppendRest is.
template <int B>
[[gnu::noinline]] void AppendRestLane(Trajectory* tr, double t, double r, const SignalLanes<B>& s,
                                      int j) {
  AppendRest(tr, t, r, LaneSignals(s, j));
}

/// The pure delays of B lanes: one record of every lane's u_cmd at each step boundary, and
/// DelayLine::At lane by lane with its operations in lanes (the same numbers), so that a stage
/// reads all lanes' delayed inputs at once instead of interpolating B records one by one.
template <int B>
class DelayLanes {
 public:
  using V = lanes::Vec<B>;
  /// tau_steps: each lane's DelayLine::tau_steps(), `delayed` the lanes that read theirs (the
  /// others read another lane's delay, whose values the kernel discards); steps: the most
  /// samples a run records.
  DelayLanes(const V& tau_steps, const lanes::Mask<B>& delayed, int steps) : tau_steps_(tau_steps) {
    samples_.reserve(static_cast<size_t>(steps) * B);
    double most = 0.0, least = 0.0;
    bool any = false;
    for (int j = 0; j < B; ++j) {
      if (!delayed[j]) continue;
      most = any ? std::max(most, tau_steps[j]) : tau_steps[j];
      least = any ? std::min(least, tau_steps[j]) : tau_steps[j];
      any = true;
    }
    for (int j = 0; j < B; ++j) {
      if (!delayed[j]) tau_steps_[j] = most;
      lane_[j] = j;
    }
    // With every delay at least 2 steps, a read at step n + fraction (fraction in [0, 1], after
    // the push of step n) lies at or below n - 1: below the newest sample, so it interpolates
    // between two recorded samples, and At(n, 1) equals At(n + 1, 0) (the same s, the same two
    // samples). From step ceil(most) + 1 on it also lies at or above 1: no lane reads before
    // the record starts, and At needs neither its clamp nor its two selects.
    // (The short read indexes the record in int32: only a record of fewer than 2^31 doubles.)
    long_delays_ = any && least >= 2.0;
    const bool int32_indices =
        static_cast<long long>(std::max(steps, 0)) * B < std::numeric_limits<int>::max();
    fast_from_ = long_delays_ && int32_indices ? static_cast<int>(std::ceil(most)) + 1
                                               : std::numeric_limits<int>::max();
  }
  /// Every lane's delay at least 2 steps: At(n, 1.0) is At(n + 1, 0.0).
  bool long_delays() const { return long_delays_; }
  // Lane vectors by reference or inline only (the kernels that use this have other targets),
  // and the record as doubles, B per step, which needs no over-aligned allocation.
  [[gnu::always_inline]] void Push(const V& u) {
    for (int j = 0; j < B; ++j) samples_.push_back(u[j]);
  }
  /// DelayLine::At(step, fraction) for every lane: 0 before the record starts, the newest sample
  /// past it, else the linear interpolation.
  [[gnu::always_inline]] V At(int step, double fraction) const {
    const V s = lanes::Splat<B>(step + fraction) - tau_steps_;
    V i0 = s, lo, hi;  // (initialised for GCC's -Wmaybe-uninitialized; every lane is set below)
    if (step >= fast_from_) {
      // 1 <= s <= newest - 1 in every lane and the record's indices fit int32 (the
      // constructor): the interpolation alone, with floor(s) as the truncation to int32 and
      // back in lanes (exact for s > 0).
      using I = lanes::Index<B>;
      const I k = __builtin_convertvector(s, I);
      i0 = __builtin_convertvector(k, V);
      const I at = k * B + lane_;
      for (int j = 0; j < B; ++j) {
        lo[j] = samples_[static_cast<size_t>(at[j])];
        hi[j] = samples_[static_cast<size_t>(at[j]) + B];
      }
      return lo + (s - i0) * (hi - lo);
    }
    const int newest = static_cast<int>(samples_.size() / B) - 1;
    for (int j = 0; j < B; ++j) {
      i0[j] = std::floor(s[j]);
      // Clamped before the conversion (s < 0 reads sample 0, and the select below discards it).
      const int i = static_cast<int>(std::clamp(i0[j], 0.0, static_cast<double>(newest)));
      lo[j] = samples_[static_cast<size_t>(i) * B + j];
      hi[j] = samples_[static_cast<size_t>(std::min(i + 1, newest)) * B + j];
    }
    const V w = s - i0;
    const V interpolated = lo + w * (hi - lo);
    const V past = lanes::Select<B>(i0 >= lanes::Splat<B>(newest), lo, interpolated);
    return lanes::Select<B>(s < lanes::Splat<B>(0.0), lanes::Splat<B>(0.0), past);
  }

 private:
  V tau_steps_;
  lanes::Index<B> lane_;  // 0, 1, ..., B - 1
  bool long_delays_ = false;
  int fast_from_ = 0;            // the first step whose reads need no clamp
  std::vector<double> samples_;  // lane j of step n at n B + j
};

}  // namespace kernel

template <int B>
CoreLanes<B> CoreLanes<B>::Gather(const LoopCore* const* cores) {
  CoreLanes l;
  const int order = cores[0]->channel.order();
  for (int j = 0; j < B; ++j) {
    const LoopCore& k = *cores[j];
    if (k.channel.order() != order) throw std::logic_error("lanes of different channel orders");
    const ShortPeriodPlant& p = k.plant;
    l.Za[j] = p.c_.Za;
    l.one_plus_Zq[j] = 1.0 + p.c_.Zq;
    l.Ma[j] = p.c_.Ma;
    l.Mq[j] = p.c_.Mq;
    l.ze_lambda[j] = p.ze_lambda_;
    l.me_lambda[j] = p.me_lambda_;
    l.nz_alpha[j] = p.nz_alpha_;
    l.nz_eta[j] = p.nz_eta_;
    l.ze_bias[j] = p.ze_bias_;
    l.me_bias[j] = p.me_bias_;
    l.nz_bias[j] = p.nz_bias_;
    l.alpha_b[j] = p.alpha_b_;
    l.minus_two_Ma0[j] = -2.0 * p.Ma0_;
    l.pitch_break[j] = p.pitch_break_ ? -1 : 0;
    for (int i = 0; i < 3; ++i) l.ky[i][j] = k.baseline.ky()[i];
    l.kr[j] = k.baseline.kr();
    for (int i = 0; i < kMaxChannelOrder; ++i) {
      l.a[i][j] = k.channel.a_[i];
      l.c[i][j] = k.channel.c_[i];
    }
    for (int i = 0; i < 3; ++i) {
      for (int m = 0; m < 3; ++m) l.A_M[i][m][j] = k.ref.A_M(i, m);
      l.b[i][j] = k.ref.b[i];
      l.b_M[i][j] = k.ref.b_M[i];
      l.Pb[i][j] = k.ref.Pb[i];
      l.theta_max[i][j] = k.projection.params().theta_max[i];
      l.minus_theta_max[i][j] = -k.projection.params().theta_max[i];
    }
    l.lambda_min[j] = k.projection.params().lambda_min;
    l.lambda_max[j] = k.projection.params().lambda_max;
  }
  return l;
}

/// The batched kernel's functions for controller type C.
template <LoopController C>
struct LanesKernel {
  static void DispatchLanes(int width, int order, bool tied, const Loop<C>* const* loops,
                            const std::vector<double>* const* r, int count, const SimOptions& opt,
                            SimulationResult* out) {
    switch (width) {
      case 2:
        return DispatchLanesOf<2>(order, tied, loops, r, count, opt, out);
      case 4:
        return DispatchLanesOf<4>(order, tied, loops, r, count, opt, out);
      case 8:
        return DispatchLanesOf<8>(order, tied, loops, r, count, opt, out);
      default:
        throw std::logic_error("RunLanes: width " + std::to_string(width));
    }
  }
  template <int B>
  static void DispatchLanesOf(int order, bool tied, const Loop<C>* const* loops,
                              const std::vector<double>* const* r, int count, const SimOptions& opt,
                              SimulationResult* out) {
    if (tied) return DispatchLanesTied<B, true>(order, loops, r, count, opt, out);
    return DispatchLanesTied<B, false>(order, loops, r, count, opt, out);
  }
  template <int B, bool kTied>
  static void DispatchLanesTied(int order, const Loop<C>* const* loops,
                                const std::vector<double>* const* r, int count,
                                const SimOptions& opt, SimulationResult* out) {
    switch (order) {
      case 3:
        return KernelLanesOn<B, 3, kTied>(loops, r, count, opt, out);
      case 4:
        return KernelLanesOn<B, 4, kTied>(loops, r, count, opt, out);
      case 5:
        return KernelLanesOn<B, 5, kTied>(loops, r, count, opt, out);
      case 6:
        return KernelLanesOn<B, 6, kTied>(loops, r, count, opt, out);
      case 7:
        return KernelLanesOn<B, 7, kTied>(loops, r, count, opt, out);
      default:
        throw std::logic_error("RunLanes: channel order " + std::to_string(order));
    }
  }

  /// KernelLanes for B lanes in one register: B = 2 compiled for the x86-64 baseline (SSE2), 4
  /// for AVX2 (with AVX-512VL's registers when the instruction set is AVX-512), 8 for AVX-512
  /// (function-level targets; RunLanes picks B = LanesFor(width, the instruction set), or 4
  /// for a chunk of at most 4 runs when that is 8, so a kernel runs only where its
  /// instructions exist). The build has
  /// -ffp-contract=off (no fused multiply-adds, which AVX-512F brings), and the operations are
  /// element-wise IEEE arithmetic: the same bits whichever runs.
  template <int B, int O, bool kTied>
  static void KernelLanesOn(const Loop<C>* const* loops, const std::vector<double>* const* r,
                            int count, const SimOptions& opt, SimulationResult* out) {
    if constexpr (B == 8) {
      KernelLanesAvx512<O, kTied>(loops, r, count, opt, out);
    } else if constexpr (B == 4) {
      if (ResolveLanesIsa(opt.lanes_isa) == LanesIsa::kAvx512) {
        KernelLanesAvx512Vl<O, kTied>(loops, r, count, opt, out);
      } else {
        KernelLanesAvx2<O, kTied>(loops, r, count, opt, out);
      }
    } else {
      KernelLanesGeneric<O, kTied>(loops, r, count, opt, out);
    }
  }
  template <int O, bool kTied>
  [[gnu::noinline]] static void KernelLanesGeneric(const Loop<C>* const* loops,
                                                   const std::vector<double>* const* r, int count,
                                                   const SimOptions& opt, SimulationResult* out) {
    KernelLanes<2, O, kTied>(loops, r, count, opt, out);
  }
  template <int O, bool kTied>
  [[gnu::noinline, gnu::target("avx2")]] static void KernelLanesAvx2(
      const Loop<C>* const* loops, const std::vector<double>* const* r, int count,
      const SimOptions& opt, SimulationResult* out) {
    KernelLanes<4, O, kTied>(loops, r, count, opt, out);
  }
  /// 4 lanes on a CPU with AVX-512: AVX2's 256-bit vectors with AVX-512VL's 32 registers
  /// (EVEX code), which keep more of a step's lane states out of memory than AVX2's 16.
  template <int O, bool kTied>
  [[gnu::noinline, gnu::target("avx2," ADAPTUNE_AVX512_TARGET)]] static void KernelLanesAvx512Vl(
      const Loop<C>* const* loops, const std::vector<double>* const* r, int count,
      const SimOptions& opt, SimulationResult* out) {
    KernelLanes<4, O, kTied>(loops, r, count, opt, out);
  }
  template <int O, bool kTied>
  [[gnu::noinline, gnu::target("avx512f,avx512dq")]] static void KernelLanesAvx512(
      const Loop<C>* const* loops, const std::vector<double>* const* r, int count,
      const SimOptions& opt, SimulationResult* out) {
    KernelLanes<8, O, kTied>(loops, r, count, opt, out);
  }

  /// Kernel's steps for `count` <= B loops at once, lane j the run of loops[j] over *r[j]: the
  /// same operations in the same order on lane vectors, so that every lane's numbers are the
  /// single run's. Lanes beyond count repeat loop 0 and are never recorded. A lane whose run ends
  /// (diverged, or its last sample) is recorded as Kernel records it and drops out: its state is
  /// reset to the trim state with r = 0 and no delay, so that it stays finite, and it goes on in
  /// lockstep, unrecorded, until every lane has ended.
  template <int B, int O, bool kTied>
  [[gnu::always_inline]] static void KernelLanes(const Loop<C>* const* loops,
                                                 const std::vector<double>* const* r, int count,
                                                 const SimOptions& opt, SimulationResult* out) {
    using V = lanes::Vec<B>;
    constexpr int ns = 3 + O + C::States(O);
    const LoopCore* cores[B];
    const C* ctrls[B];
    for (int j = 0; j < B; ++j) {
      const Loop<C>* l = loops[j < count ? j : 0];
      cores[j] = &l->core();
      ctrls[j] = &l->controller();
    }
    const CoreLanes<B> core = CoreLanes<B>::Gather(cores);
    const typename C::template Lanes<B> ctrl(ctrls);
    const double h = opt.dt;
    const double h2 = 0.5 * h;
    const double h6 = h / 6.0;

    int N[B];
    bool active[B], ended[B];
    kernel::Recorder record[B];
    lanes::Mask<B> delayed{};  // all bits set in a lane with a pure delay (0 once it drops out)
    V tau_steps = lanes::Splat<B>(0.0);
    bool any_delayed = false;
    int live = 0, most_steps = 0;
    for (int j = 0; j < B; ++j) {
      active[j] = ended[j] = false;
      N[j] = 0;
      if (j >= count) continue;
      SimulationResult& res = out[j];
      res = SimulationResult{};
      res.dt = opt.dt;
      N[j] = static_cast<int>(r[j]->size()) - 1;
      most_steps = std::max(most_steps, N[j] + 1);
      record[j].Open(&res.traj, N[j] + 1, opt.record);
      const bool has_delay = DelayLine::Active(cores[j]->tau);
      if (kTied && has_delay) throw std::logic_error("a tied kernel run with a pure delay");
      if (!kTied && has_delay) {
        delayed[j] = -1;
        tau_steps[j] = DelayLine::Steps(cores[j]->tau, h);
        any_delayed = true;
      }
      active[j] = true;
      ++live;
    }
    kernel::DelayLanes<B> delay(tau_steps, delayed, any_delayed ? most_steps + 1 : 0);
    // Each lane's command, read without a test: command[j][n & index_mask[j]] is its run's sample
    // n while it is live, then the one zero. (A vector of zeros per batch for them, tried first,
    // made MRAC's lanes at B = 4 about 2x slower on an AVX-512 host, for a reason not found: perf
    // stat counted the same page faults.)
    static constexpr double kZero = 0.0;
    const double* command[B];
    int index_mask[B];
    for (int j = 0; j < B; ++j) {
      command[j] = active[j] ? r[j]->data() : &kZero;
      index_mask[j] = active[j] ? -1 : 0;
    }
    // The first sample at which a live lane ends; a lane that ended this step (trim to reset).
    int next_end = most_steps;
    for (int j = 0; j < B; ++j)
      if (active[j]) next_end = std::min(next_end, N[j]);
    bool any_ended = false;
    // The delayed input at t_n: the last step's read at t_n when every delay is at least 2 steps.
    const bool reuse_end_read = !kTied && any_delayed && delay.long_delays();
    V u_end{};  // the delayed input at t_n + h, read in stage 4
    const V divergence_nz = lanes::Splat<B>(opt.divergence_nz);

    // The tied model block, which the RK4 sums skip (kernel::TiedBlock).
    using Tied = kernel::TiedBlock<C, O, kTied>;
    constexpr int skip_begin = Tied::begin;
    constexpr int skip_end = Tied::end;
    V x[ns] = {}, k1[ns] = {}, k2[ns] = {}, k3[ns] = {}, k4[ns] = {}, xs[ns] = {};
    ctrl.Initial(x + 3 + O);
    V trim[ns];
    for (int i = 0; i < ns; ++i) trim[i] = x[i];
    // The signals of the samples n and n - 1 (`last`, the one a lane that diverges at n ends
    // with; before the first sample, the default), so that no step copies them.
    SignalLanes<B> sample[2], s;
    // The real channel's input: the delayed record in a lane with a delay, else the stage's
    // u_cmd. `delayed_input` is DelayLanes::At of this step at the stage's fraction.
#define ADAPTUNE_U_REAL(delayed_input, u_cmd) \
  (kTied || !any_delayed ? (u_cmd) : lanes::Select<B>(delayed, (delayed_input), (u_cmd)))
    for (int n = 0;; ++n) {
      const double t = n * h;
      SignalLanes<B>& s0 = sample[n & 1];
      const SignalLanes<B>& last = sample[(n & 1) ^ 1];
      V rn;
      for (int j = 0; j < B; ++j) rn[j] = command[j][n & index_mask[j]];
      core.template Evaluate<O>(x, rn, &s0);
      ctrl.template Evaluate<O, kTied>(core, x, rn, &s0);
      V sum0 = lanes::Splat<B>(0.0), sum1 = lanes::Splat<B>(0.0);
      int i = 0;
      for (; i + 1 < ns; i += 2) {
        sum0 += x[Tied::SameAs(i)];
        sum1 += x[Tied::SameAs(i + 1)];
      }
      if (i < ns) sum0 += x[Tied::SameAs(i)];
      const V sum = sum0 + sum1;
      // Every lane finite and within the limit (the common case) in a few lane operations; only
      // otherwise lane by lane, the single run's test. z is +0 where sum, nz and u_cmd are all
      // finite and NaN where one is not, so that one compare tests the four conditions
      // (compares combined by & are scalarised: CoreLanes::Limit).
      const V z = ((sum - sum) + (s0.nz - s0.nz)) + (s0.u_cmd - s0.u_cmd);
      const lanes::Mask<B> fine = ((s0.nz < 0.0 ? -s0.nz : s0.nz) + z) <= divergence_nz;
      bool all_fine = true;
      for (int j = 0; j < B; ++j) all_fine &= fine[j] != 0;
      for (int j = 0; j < B && !all_fine; ++j) {
        if (!active[j]) continue;
        const bool finite =
            std::isfinite(sum[j]) && std::isfinite(s0.nz[j]) && std::isfinite(s0.u_cmd[j]);
        if (!finite || std::abs(s0.nz[j]) > opt.divergence_nz) {
          out[j].status = SimStatus::kDiverged;
          out[j].message = kernel::DivergedMessage(finite, s0.nz[j], t, opt.divergence_nz);
          out[j].final_signals = kernel::LaneSignals(last, j);
          // The last sample kept is n - 1, after n steps.
          if (n > 0) out[j].t_end = (n - 1) * h;
          out[j].steps = n;
          record[j].Finish(n);
          command[j] = &kZero;
          index_mask[j] = 0;
          active[j] = false;
          ended[j] = any_ended = true;
          --live;
        }
      }
      if (live == 0) break;
      if (!kTied && any_delayed) delay.Push(s0.u_cmd);
      // Stage 1 at t_n; its eta_rate belongs to the sample.
      core.template Derivatives<O>(
          x, rn, ADAPTUNE_U_REAL(reuse_end_read && n > 0 ? u_end : delay.At(n, 0.0), s0.u_cmd), &s0,
          k1);
      ctrl.template Derivatives<O, kTied>(core, x, rn, &s0, k1);
      for (int j = 0; j < B; ++j) {
        if (active[j] && record[j].Append(n, s0.nz[j], s0.u_cmd[j]))
          kernel::AppendRestLane(&out[j].traj, t, rn[j], s0, j);
      }
      if (n == next_end) {
        next_end = most_steps;
        for (int j = 0; j < B; ++j) {
          if (!active[j]) continue;
          if (n == N[j]) {
            out[j].final_signals = kernel::LaneSignals(s0, j);
            out[j].t_end = t;
            out[j].steps = n;
            record[j].Finish(n + 1);
            command[j] = &kZero;
            index_mask[j] = 0;
            active[j] = false;
            ended[j] = any_ended = true;
            --live;
          } else {
            next_end = std::min(next_end, N[j]);
          }
        }
      }
      if (live == 0) break;

      // Stages 2 and 3 read the record at the same time, t_n + h/2.
      const V u_half = !kTied && any_delayed ? delay.At(n, 0.5) : V{};
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h2 * k1[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h2 * k1[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(u_half, s.u_cmd), &s, k2);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k2);
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h2 * k2[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h2 * k2[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(u_half, s.u_cmd), &s, k3);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k3);
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h * k3[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h * k3[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      if (!kTied && any_delayed) u_end = delay.At(n, 1.0);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(u_end, s.u_cmd), &s, k4);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k4);
      for (int i = 0; i < skip_begin; ++i) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      for (int i = skip_end; i < ns; ++i) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      ctrl.template AfterStep<O>(core, x, n + 1, h);
      if (any_ended) {
        for (int j = 0; j < B; ++j) {
          if (!ended[j]) continue;
          // Dropped out in this step: back to trim, harmless until the others end.
          for (int i = 0; i < ns; ++i) x[i][j] = trim[i][j];
          delayed[j] = 0;
          ended[j] = false;
        }
        any_ended = false;
      }
    }
  }

#undef ADAPTUNE_U_REAL
};

template <LoopController C>
void Loop<C>::RunLanes(const LoopBase* const* loops, const std::vector<double>* const* r, int n,
                       int width, const SimOptions& opt, SimulationResult* out) const {
  for (int i = 0; i < n; ++i)
    if (!BatchesWith(*loops[i], opt))
      throw std::logic_error("RunLanes: a loop that does not batch with this one");
  if constexpr (requires { typename C::template Lanes<2>; }) {
    const int order = core_.channel.order();
    // The lanes one kernel holds: at most one register of the instruction set.
    const int lanes = LanesFor(width, ResolveLanesIsa(opt.lanes_isa));
    if (order >= 3 && order <= 7 && lanes > 1) {
      const bool tied = Tied(opt);
      for (int i = 0; i < n; i += lanes) {
        const int count = std::min(lanes, n - i);
        if (count == 1) {
          out[i] = loops[i]->Run(*r[i], opt);
          continue;
        }
        const Loop* group[8];
        for (int j = 0; j < count; ++j) group[j] = static_cast<const Loop*>(loops[i + j]);
        // A chunk of at most 4 runs (a tail, or a late round of margin checks) takes the
        // 4-lane kernel: on the AVX-512 host it costs 0.67x the 8-lane one (MRAC, 2.33 against
        // 3.45 ms), and the same bits. Not 2 lanes: SSE2's kernel costs more than 4 lanes of
        // AVX-512VL (2.55 ms). (Lanes that drop out inside a kernel stay in it.)
        const int kernel = lanes == 8 && count <= 4 ? 4 : lanes;
        LanesKernel<C>::DispatchLanes(kernel, order, tied, group, r + i, count, opt, out + i);
      }
      return;
    }
  }
  LoopBase::RunLanes(loops, r, n, width, opt, out);
}

}  // namespace adaptune
