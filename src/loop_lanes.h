#pragma once
// The batched lockstep kernel of Loop<C> (Loop::RunLanes): B runs of one controller type and
// channel order in lanes (src/lanes.h), each lane the single-run kernel's operations
// (src/loop_kernel.h) in the same order on lane vectors. Include this only in a controller's
// *_lanes.cc file, which instantiates Loop<C>::RunLanes for its controller type(s): a
// translation unit of its own, so that the single-run kernel's unit is compiled as before.
#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/lanes.h"
#include "src/loop_kernel.h"

namespace adaptune {
namespace kernel {

/// Append for lane j of the batched kernel: the same columns from the lane's signals.
template <int B>
inline void AppendLane(Trajectory* tr, double t, double r, const SignalLanes<B>& s, int j,
                       Record rec) {
  tr->nz.push_back(s.nz[j]);
  if (rec == Record::kNz) return;
  tr->u_cmd.push_back(s.u_cmd[j]);
  if (rec == Record::kCost) return;
  tr->t.push_back(t);
  tr->r.push_back(r);
  tr->q.push_back(s.q[j]);
  tr->alpha.push_back(s.alpha[j]);
  tr->eta.push_back(s.eta[j]);
  tr->eta_rate.push_back(s.eta_rate[j]);
  tr->eta_hat.push_back(s.eta_hat[j]);
  tr->u_c.push_back(s.u_c[j]);
  tr->nz_m.push_back(s.nz_m[j]);
  tr->q_m.push_back(s.q_m[j]);
  tr->lambda_hat.push_back(s.lambda_hat[j]);
  tr->theta_nz.push_back(s.theta[0][j]);
  tr->theta_q.push_back(s.theta[1][j]);
  tr->theta_eI.push_back(s.theta[2][j]);
}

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

/// The message of a run that diverged at time t (the single-run kernel's words).
inline std::string DivergedMessage(bool finite, double nz, double t, double divergence_nz) {
  std::ostringstream os;
  if (!finite) {
    os << "non-finite state at t = " << t << " s";
  } else {
    os << "|nz| = " << std::abs(nz) << " g exceeded " << divergence_nz << " g at t = " << t << " s";
  }
  return os.str();
}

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
  /// for AVX2, 8 for AVX-512F (function-level targets; RunLanes picks B = LanesFor(width, the
  /// instruction set), so a kernel runs only where its instructions exist). The build has
  /// -ffp-contract=off (no fused multiply-adds, which AVX-512F brings), and the operations are
  /// element-wise IEEE arithmetic: the same bits whichever runs.
  template <int B, int O, bool kTied>
  static void KernelLanesOn(const Loop<C>* const* loops, const std::vector<double>* const* r,
                            int count, const SimOptions& opt, SimulationResult* out) {
    if constexpr (B == 8) {
      KernelLanesAvx512<O, kTied>(loops, r, count, opt, out);
    } else if constexpr (B == 4) {
      KernelLanesAvx2<O, kTied>(loops, r, count, opt, out);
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
  template <int O, bool kTied>
  [[gnu::noinline, gnu::target("avx512f,avx512dq")]] static void KernelLanesAvx512(
      const Loop<C>* const* loops, const std::vector<double>* const* r, int count,
      const SimOptions& opt, SimulationResult* out) {
    KernelLanes<8, O, kTied>(loops, r, count, opt, out);
  }

  /// The delayed input of lane j where it has a delay, else the stage's u_cmd.
  template <int B>
  [[gnu::always_inline]] static lanes::Vec<B> URealLanes(const bool* delayed,
                                                         const std::vector<DelayLine>& delay, int n,
                                                         double fraction, lanes::Vec<B> u_cmd) {
    for (int j = 0; j < B; ++j)
      if (delayed[j]) u_cmd[j] = delay[j].At(n, fraction);
    return u_cmd;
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
    bool active[B], delayed[B], ended[B];
    std::vector<DelayLine> delay;
    delay.reserve(B);
    int live = 0;
    for (int j = 0; j < B; ++j) {
      active[j] = delayed[j] = ended[j] = false;
      N[j] = 0;
      if (j >= count) {
        delay.emplace_back(0.0, h, 0);
        continue;
      }
      SimulationResult& res = out[j];
      res = SimulationResult{};
      res.dt = opt.dt;
      N[j] = static_cast<int>(r[j]->size()) - 1;
      kernel::Reserve(&res.traj, N[j] + 1, opt.record);
      delay.emplace_back(cores[j]->tau, h, N[j] + 1);
      if (kTied && delay[j].active()) throw std::logic_error("a tied kernel run with a pure delay");
      delayed[j] = !kTied && delay[j].active();
      active[j] = true;
      ++live;
    }

    V x[ns] = {}, k1[ns] = {}, k2[ns] = {}, k3[ns] = {}, k4[ns] = {}, xs[ns] = {};
    ctrl.Initial(x + 3 + O);
    V trim[ns];
    for (int i = 0; i < ns; ++i) trim[i] = x[i];
    SignalLanes<B> s0, s, last;
    // The delayed input of lane j where it has a delay, else the stage's u_cmd.
#define ADAPTUNE_U_REAL(n, fraction, u_cmd) \
  (kTied ? (u_cmd) : URealLanes<B>(delayed, delay, n, fraction, u_cmd))
    for (int n = 0;; ++n) {
      const double t = n * h;
      V rn;
      for (int j = 0; j < B; ++j) rn[j] = active[j] ? (*r[j])[n] : 0.0;
      core.template Evaluate<O>(x, rn, &s0);
      ctrl.template Evaluate<O, kTied>(core, x, rn, &s0);
      V sum0 = lanes::Splat<B>(0.0), sum1 = lanes::Splat<B>(0.0);
      int i = 0;
      for (; i + 1 < ns; i += 2) {
        sum0 += x[i];
        sum1 += x[i + 1];
      }
      if (i < ns) sum0 += x[i];
      const V sum = sum0 + sum1;
      for (int j = 0; j < B; ++j) {
        if (!active[j]) continue;
        const bool finite =
            std::isfinite(sum[j]) && std::isfinite(s0.nz[j]) && std::isfinite(s0.u_cmd[j]);
        if (!finite || std::abs(s0.nz[j]) > opt.divergence_nz) {
          out[j].status = SimStatus::kDiverged;
          out[j].message = kernel::DivergedMessage(finite, s0.nz[j], t, opt.divergence_nz);
          out[j].final_signals = kernel::LaneSignals(last, j);
          active[j] = false;
          ended[j] = true;
          --live;
        }
      }
      if (live == 0) break;
      if constexpr (!kTied) {
        for (int j = 0; j < B; ++j)
          if (delayed[j]) delay[j].Push(s0.u_cmd[j]);
      }
      // Stage 1 at t_n; its eta_rate belongs to the sample.
      core.template Derivatives<O>(x, rn, ADAPTUNE_U_REAL(n, 0.0, s0.u_cmd), &s0, k1);
      ctrl.template Derivatives<O, kTied>(core, x, rn, &s0, k1);
      for (int j = 0; j < B; ++j) {
        if (!active[j]) continue;
        kernel::AppendLane(&out[j].traj, t, rn[j], s0, j, opt.record);
        out[j].t_end = t;
        if (n == N[j]) {
          out[j].final_signals = kernel::LaneSignals(s0, j);
          active[j] = false;
          ended[j] = true;
          --live;
        }
      }
      if (live == 0) break;
      last = s0;

      for (int i = 0; i < ns; ++i) xs[i] = x[i] + h2 * k1[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(n, 0.5, s.u_cmd), &s, k2);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k2);
      for (int i = 0; i < ns; ++i) xs[i] = x[i] + h2 * k2[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(n, 0.5, s.u_cmd), &s, k3);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k3);
      for (int i = 0; i < ns; ++i) xs[i] = x[i] + h * k3[i];
      core.template Evaluate<O>(xs, rn, &s);
      ctrl.template Evaluate<O, kTied>(core, xs, rn, &s);
      core.template Derivatives<O>(xs, rn, ADAPTUNE_U_REAL(n, 1.0, s.u_cmd), &s, k4);
      ctrl.template Derivatives<O, kTied>(core, xs, rn, &s, k4);
      for (int i = 0; i < ns; ++i) x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
      ctrl.template AfterStep<O>(core, x, n + 1, h);
      for (int j = 0; j < B; ++j) {
        if (active[j]) {
          out[j].steps = n + 1;
        } else if (ended[j]) {
          // Dropped out in this step: back to trim, harmless until the others end.
          for (int i = 0; i < ns; ++i) x[i][j] = trim[i][j];
          delayed[j] = false;
          ended[j] = false;
        }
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
        LanesKernel<C>::DispatchLanes(lanes, order, tied, group, r + i, count, opt, out + i);
      }
      return;
    }
  }
  LoopBase::RunLanes(loops, r, n, width, opt, out);
}

}  // namespace adaptune
