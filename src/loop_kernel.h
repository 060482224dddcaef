#pragma once
// The closed loop of one controller type C and its RK4 kernel, templated on C and on the input
// channel's order O so that every (C, O) pair is one straight-line kernel with a fixed-size
// state, as Drake's systems are templated on their scalar type. Include this only in a
// controller's own .cc file, which instantiates MakeLoop<C> (registry.h) once.
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/simulator.h"

namespace adaptune {
namespace kernel {

/// Room for n samples in a full record's columns other than nz and u_cmd (AppendRest).
inline void ReserveRest(Trajectory* tr, size_t n) {
  for (auto* v :
       {&tr->t, &tr->r, &tr->q, &tr->alpha, &tr->eta, &tr->eta_rate, &tr->eta_hat, &tr->u_c,
        &tr->nz_m, &tr->q_m, &tr->lambda_hat, &tr->theta_nz, &tr->theta_q, &tr->theta_eI})
    v->reserve(n);
}

/// A run's record, written by the step loop without a call: nz and u_cmd are sized for every
/// sample up front and written by index, and Finish trims them to the samples kept. A full
/// record's other columns are appended out of line (AppendRest), behind one branch. (Appending
/// through push_back cost a call per step, around which the loop's registers were saved and
/// restored.)
class Recorder {
 public:
  Recorder() = default;
  Recorder(Trajectory* tr, size_t n, Record rec) { Open(tr, n, rec); }
  /// Room for n samples in tr.
  void Open(Trajectory* tr, size_t n, Record rec) {
    tr_ = tr;
    rec_ = rec;
    tr->nz.resize(n);
    nz_ = tr->nz.data();
    if (rec == Record::kNz) return;
    tr->u_cmd.resize(n);
    u_cmd_ = tr->u_cmd.data();
    if (rec == Record::kAll) ReserveRest(tr, n);
  }
  /// Sample n's nz and u_cmd; true when the record is full and AppendRest must add the rest.
  [[gnu::always_inline]] bool Append(int n, double nz, double u_cmd) {
    nz_[n] = nz;
    if (rec_ == Record::kNz) return false;
    u_cmd_[n] = u_cmd;
    return rec_ == Record::kAll;
  }
  /// Keeps the first `kept` samples.
  void Finish(size_t kept) {
    tr_->nz.resize(kept);
    if (rec_ != Record::kNz) tr_->u_cmd.resize(kept);
  }

 private:
  Trajectory* tr_ = nullptr;
  Record rec_ = Record::kAll;
  double* nz_ = nullptr;
  double* u_cmd_ = nullptr;
};

/// The columns of a full record other than nz and u_cmd (Recorder).
[[gnu::noinline]] inline void AppendRest(Trajectory* tr, double t, double r, const LoopSignals& s) {
  tr->t.push_back(t);
  tr->r.push_back(r);
  tr->q.push_back(s.q);
  tr->alpha.push_back(s.alpha);
  tr->eta.push_back(s.eta);
  tr->eta_rate.push_back(s.eta_rate);
  tr->eta_hat.push_back(s.eta_hat);
  tr->u_c.push_back(s.u_c);
  tr->nz_m.push_back(s.nz_m);
  tr->q_m.push_back(s.q_m);
  tr->lambda_hat.push_back(s.lambda_hat);
  tr->theta_nz.push_back(s.theta[0]);
  tr->theta_q.push_back(s.theta[1]);
  tr->theta_eI.push_back(s.theta[2]);
}

/// The message of a run that diverged at time t, with its nz there (both kernels' words).
inline std::string DivergedMessage(bool finite, double nz, double t, double divergence_nz) {
  std::ostringstream os;
  if (!finite) {
    os << "non-finite state at t = " << t << " s";
  } else {
    os << "|nz| = " << std::abs(nz) << " g exceeded " << divergence_nz << " g at t = " << t << " s";
  }
  return os.str();
}

/// acc = k1 + 2 k2 + 2 k3 for the n states at `at`, eight at a time in GCC's vector extension
/// (one AVX-512 instruction per operation, or four SSE2 ones): the part of the RK4 sum that does
/// not wait for stage 4, off the step's critical path, with each state's operations in the
/// scalar sum's order, so the same bits. The last block may run past the n states, into the
/// skipped block, the next range's states (the same values, which that range's own call writes
/// again) or the arrays' padding.
template <int n>
[[gnu::always_inline]] inline void PartialSum(const double* k1, const double* k2, const double* k3,
                                              double* acc, int at) {
  using D8 = double __attribute__((vector_size(64)));
  for (int i = at; i < at + n; i += 8) {
    D8 a, b, c;
    __builtin_memcpy(&a, k1 + i, sizeof a);
    __builtin_memcpy(&b, k2 + i, sizeof b);
    __builtin_memcpy(&c, k3 + i, sizeof c);
    const D8 two = {2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0};
    const D8 r = a + two * b + two * c;
    __builtin_memcpy(acc + i, &r, sizeof r);
  }
}

/// The block of states a tied kernel does not integrate: the controllers' model of the channel,
/// C::ModelStates(O) states at 3 + O (LoopCore::ModelOutput). Its states are the real channel's,
/// and ModelOutput and ModelDerivatives never read them. The RK4 sums skip [begin, end), and the
/// finiteness sum reads state SameAs(i) for state i, the real channel's state within the block
/// (the same number, so the same sum). Untied, the block is empty.
template <class C, int O, bool kTied>
struct TiedBlock {
  static_assert(C::ModelStates(O) == 0 || C::ModelStates(O) == O,
                "the model of the channel is the whole channel, first in C's block");
  static constexpr int begin = 3 + O;
  static constexpr int end = kTied ? 3 + O + C::ModelStates(O) : begin;
  static constexpr int SameAs(int i) { return i < begin || i >= end ? i : i - O; }
};

}  // namespace kernel

template <LoopController C>
class Loop final : public LoopBase {
 public:
  Loop(const CaseConfig& cfg, const PlantParams& truth, double tau)
      : core_(cfg, truth, tau), ctrl_(cfg, core_) {}

  const LoopCore& core() const override { return core_; }
  int num_states() const override {
    return 3 + core_.channel.order() + C::States(core_.channel.order());
  }

  /// The batched lockstep kernel (src/loop_lanes.h), instantiated in C's own *_lanes.cc file so
  /// that the slow-to-compile lane kernels stay out of this translation unit.
  void RunLanes(const LoopBase* const* loops, const std::vector<double>* const* r, int n, int width,
                const SimOptions& opt, SimulationResult* out) const override;
  /// C, for the batched kernel.
  const C& controller() const { return ctrl_; }

  SimulationResult Run(const std::vector<double>& r, const SimOptions& opt) const override {
    // The orders a short-period input channel has in practice (the paper's is 5); others run
    // through the general kernel. Without a pure delay the controllers' model of the channel
    // is tied to the real channel (LoopCore::ModelOutput): a kernel of its own.
    // The kernel for AVX-512 where the CPU has it (ResolveKernelIsa).
    const bool wide = ResolveKernelIsa(opt.kernel_isa) == LanesIsa::kAvx512;
    if (core_.tau > 0.0 || !opt.tie_model_channel)
      return wide ? Dispatch<false, true>(r, opt) : Dispatch<false, false>(r, opt);
    return wide ? Dispatch<true, true>(r, opt) : Dispatch<true, false>(r, opt);
  }

 private:
  template <bool kTied, bool kWide>
  SimulationResult Dispatch(const std::vector<double>& r, const SimOptions& opt) const {
    switch (core_.channel.order()) {
      case 3:
        return Kernel<3, kTied, kWide>(r, opt);
      case 4:
        return Kernel<4, kTied, kWide>(r, opt);
      case 5:
        return Kernel<5, kTied, kWide>(r, opt);
      case 6:
        return Kernel<6, kTied, kWide>(r, opt);
      case 7:
        return Kernel<7, kTied, kWide>(r, opt);
      default:
        return Kernel<0, false, kWide>(r, opt);
    }
  }
  template <int O, bool kTied, bool kWide>
  SimulationResult Kernel(const std::vector<double>& r, const SimOptions& opt) const {
    if constexpr (kWide) {
      return KernelAvx512<O, kTied>(r, opt);
    } else {
      return KernelBody<O, kTied>(r, opt);
    }
  }
  /// The same kernel compiled for AVX-512F, DQ and VL (a function-level target, picked at run
  /// time): EVEX code whose 32 vector registers keep more of the step's states and stage
  /// derivatives out of memory. No fused multiply-add (-ffp-contract=off), and Eigen, compiled
  /// for the default target, keeps its SSE2 code paths: every result the same bits.
  template <int O, bool kTied>
  [[gnu::noinline, gnu::target(ADAPTUNE_AVX512_TARGET)]] SimulationResult KernelAvx512(
      const std::vector<double>& r, const SimOptions& opt) const {
    return KernelBody<O, kTied>(r, opt);
  }

  // The largest stacked state the general kernel (O = 0) holds.
  static constexpr int kMaxStates = 3 + kMaxChannelOrder + C::States(kMaxChannelOrder);

  template <int O, bool kTied>
  [[gnu::always_inline]] static void Eval(const LoopCore& core, const C& ctrl, const double* x,
                                          double r, LoopSignals* s) {
    core.Evaluate<O>(x, r, s);
    ctrl.template Evaluate<O, kTied>(core, x, r, s);
  }
  // The real channel's derivatives come first, then the controller's (in a tied kernel without
  // the model's: it is not integrated).
  template <int O, bool kTied>
  [[gnu::always_inline]] static void Deriv(const LoopCore& core, const C& ctrl, const double* x,
                                           double r, double u_real, LoopSignals* s, double* dx) {
    core.Derivatives<O>(x, r, u_real, s, dx);
    ctrl.template Derivatives<O, kTied>(core, x, r, s, dx);
  }

  // Fixed-step classical RK4; u_cmd is evaluated from each stage's state, the pure delay reads
  // the record of u_cmd at step boundaries, and the controller's after-step hook runs after
  // each step. A non-finite state or |nz| > divergence_nz ends the run as diverged.
  template <int O, bool kTied>
  [[gnu::always_inline]] inline SimulationResult KernelBody(const std::vector<double>& r,
                                                            const SimOptions& opt) const {
    constexpr int kStates = O > 0 ? 3 + O + C::States(O) : kMaxStates;
    const int ns = O > 0 ? kStates : num_states();
    // Room for the partial RK4 sum's last block of 8 (kernel::PartialSum).
    constexpr int kCapacity = (kStates + 7) / 8 * 8 + 8;
    using Vec = std::array<double, kCapacity>;

    SimulationResult res;
    res.dt = opt.dt;
    const int N = static_cast<int>(r.size()) - 1;
    const double h = opt.dt;
    const double h2 = 0.5 * h;
    const double h6 = h / 6.0;
    kernel::Recorder record(&res.traj, N + 1, opt.record);
    DelayLine delay(core_.tau, h, N + 1);
    if (kTied && delay.active()) throw std::logic_error("a tied kernel run with a pure delay");
    const bool delayed = !kTied && delay.active();

    // The tied model block, which the RK4 sums skip (kernel::TiedBlock).
    using Tied = kernel::TiedBlock<C, O, kTied>;
    constexpr int skip_begin = Tied::begin;
    constexpr int skip_end = Tied::end;
    // The loop's parameters copied into this frame: no store of the step loop (the record's)
    // can reach them, so the compiler reads them where they are used instead of reloading each
    // one from the loop object and spilling it every step.
    const LoopCore core = core_;
    const C ctrl = ctrl_;
    Vec x{}, k1{}, k2{}, k3{}, k4{}, xs{}, acc{};
    ctrl_.Initial(x.data() + core_.ControllerOffset<O>());
    // The signals of the samples n and n - 1 (the one a run that diverges at n ends with; before
    // the first sample, the default), so that no step copies them.
    LoopSignals sample[2], s;
    for (int n = 0;; ++n) {
      const double t = n * h;
      const double rn = r[n];
      LoopSignals& s0 = sample[n & 1];
      Eval<O, kTied>(core, ctrl, x.data(), rn, &s0);
      // One sum tells whether any state is non-finite; two partial sums, so that it vectorises.
      double sum0 = 0.0, sum1 = 0.0;
      int i = 0;
      for (; i + 1 < ns; i += 2) {
        sum0 += x[Tied::SameAs(i)];
        sum1 += x[Tied::SameAs(i + 1)];
      }
      if (i < ns) sum0 += x[Tied::SameAs(i)];
      const double sum = sum0 + sum1;
      const bool finite = std::isfinite(sum) && std::isfinite(s0.nz) && std::isfinite(s0.u_cmd);
      if (!finite || std::abs(s0.nz) > opt.divergence_nz) {
        res.status = SimStatus::kDiverged;
        res.message = kernel::DivergedMessage(finite, s0.nz, t, opt.divergence_nz);
        res.final_signals = sample[(n & 1) ^ 1];
        // The last sample kept is n - 1, after n steps.
        if (n > 0) res.t_end = (n - 1) * h;
        res.steps = n;
        record.Finish(n);
        break;
      }
      if (delayed) delay.Push(s0.u_cmd);
      // Stage 1 at t_n; its eta_rate belongs to the sample.
      Deriv<O, kTied>(core, ctrl, x.data(), rn, delayed ? delay.At(n, 0.0) : s0.u_cmd, &s0,
                      k1.data());
      if (record.Append(n, s0.nz, s0.u_cmd)) kernel::AppendRest(&res.traj, t, rn, s0);
      if (n == N) {
        res.final_signals = s0;
        res.t_end = t;
        res.steps = n;
        record.Finish(n + 1);
        break;
      }

      // Stages 2 and 3 read the record at the same time, t_n + h/2.
      const double u_half = delayed ? delay.At(n, 0.5) : 0.0;
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h2 * k1[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h2 * k1[i];
      Eval<O, kTied>(core, ctrl, xs.data(), rn, &s);
      Deriv<O, kTied>(core, ctrl, xs.data(), rn, delayed ? u_half : s.u_cmd, &s, k2.data());
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h2 * k2[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h2 * k2[i];
      Eval<O, kTied>(core, ctrl, xs.data(), rn, &s);
      Deriv<O, kTied>(core, ctrl, xs.data(), rn, delayed ? u_half : s.u_cmd, &s, k3.data());
      // k1 + 2 k2 + 2 k3 of the RK4 sum, in the order the sum is written.
      if constexpr (O > 0) {
        kernel::PartialSum<skip_begin>(k1.data(), k2.data(), k3.data(), acc.data(), 0);
        kernel::PartialSum<kStates - skip_end>(k1.data(), k2.data(), k3.data(), acc.data(),
                                               skip_end);
      } else {
        for (int i = 0; i < ns; ++i) acc[i] = k1[i] + 2.0 * k2[i] + 2.0 * k3[i];
      }
      for (int i = 0; i < skip_begin; ++i) xs[i] = x[i] + h * k3[i];
      for (int i = skip_end; i < ns; ++i) xs[i] = x[i] + h * k3[i];
      Eval<O, kTied>(core, ctrl, xs.data(), rn, &s);
      Deriv<O, kTied>(core, ctrl, xs.data(), rn, delayed ? delay.At(n, 1.0) : s.u_cmd, &s,
                      k4.data());
      for (int i = 0; i < skip_begin; ++i) x[i] += h6 * (acc[i] + k4[i]);
      for (int i = skip_end; i < ns; ++i) x[i] += h6 * (acc[i] + k4[i]);
      ctrl.template AfterStep<O>(core, x.data(), n + 1, h);
    }
    return res;
  }

  LoopCore core_;
  C ctrl_;
};

template <LoopController C>
std::shared_ptr<const LoopBase> MakeLoop(const CaseConfig& cfg, const PlantParams& truth,
                                         double tau) {
  return std::make_shared<const Loop<C>>(cfg, truth, tau);
}

}  // namespace adaptune
