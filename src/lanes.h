#pragma once
// Lane vectors for the batched lockstep kernel (src/loop_lanes.h, Loop::RunLanes): B
// independent runs of one controller type and channel order side by side, structure of arrays,
// one GCC vector of B doubles per signal. Every operation is element-wise IEEE arithmetic, so a
// lane computes exactly what the single-run kernel computes when the operations are written in
// the same order (no -ffast-math, and without -mfma there is no contraction into fused
// multiply-adds). The per-lane parameters (plant, baseline, channel, reference model,
// projection) are gathered here from B LoopCores; each controller gathers its own in its
// nested Lanes<B> (src/controllers/*.h), whose arithmetic mirrors its scalar Evaluate,
// Derivatives and AfterStep operation by operation. The tests (tests/src/batch_test.cc)
// compare every lane with the single run bit for bit.
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/baseline.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/plant.h"
#include "adaptune/src/reference_model.h"

// Lane vectors are passed to and returned from always_inline helpers only, so GCC's note that
// their ABI differs between instruction sets (-Wpsabi) does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace adaptune {

struct LoopCore;
struct LoopSignals;

/// The instruction set of a kernel (the batched kernel's, SimOptions::lanes_isa, and the
/// single-run kernel's, SimOptions::kernel_isa): the best this CPU has, or a given one (tests).
enum class LanesIsa { kBest, kGeneric, kAvx2, kAvx512 };
/// The subsets of AVX-512 that kAvx512 means: the function-level target of every kernel for
/// AVX-512 (src/loop_kernel.h, src/loop_lanes.h), the three features BestLanesIsa asks the CPU
/// for (__builtin_cpu_supports takes one literal each), and their name in messages.
#define ADAPTUNE_AVX512_TARGET "avx512f,avx512dq,avx512vl"
inline constexpr const char* kAvx512Features = "AVX-512F, DQ and VL";
/// kGeneric (x86-64's SSE2), kAvx2 or kAvx512 (ADAPTUNE_AVX512_TARGET), what this CPU runs.
inline LanesIsa BestLanesIsa() {
  static const LanesIsa best = __builtin_cpu_supports("avx512f") &&
                                       __builtin_cpu_supports("avx512dq") &&
                                       __builtin_cpu_supports("avx512vl")
                                   ? LanesIsa::kAvx512
                               : __builtin_cpu_supports("avx2") ? LanesIsa::kAvx2
                                                                : LanesIsa::kGeneric;
  return best;
}
/// `requested`, or the best for kBest. @throws std::invalid_argument if this CPU lacks it.
inline LanesIsa ResolveLanesIsa(LanesIsa requested) {
  const LanesIsa best = BestLanesIsa();
  if (requested == LanesIsa::kBest) return best;
  if (static_cast<int>(requested) > static_cast<int>(best))
    throw std::invalid_argument(
        "SimOptions::lanes_isa: this CPU has no " +
        std::string(requested == LanesIsa::kAvx2 ? "AVX2" : kAvx512Features));
  return requested;
}
/// The lanes of one register of `isa` (not kBest): 8 (AVX-512), 4 (AVX2), 2 (SSE2).
inline int RegisterLanes(LanesIsa isa) {
  return isa == LanesIsa::kAvx512 ? 8 : isa == LanesIsa::kAvx2 ? 4 : 2;
}
/// The lanes one batched kernel holds for a requested width (1, 2, 4, 8) on `isa`: at most one
/// register's (a wider request runs as several kernels of one register each).
inline int LanesFor(int width, LanesIsa isa) {
  const int r = RegisterLanes(isa);
  return width < r ? width : r;
}
/// The instruction set of the single-run kernel (LoopBase::Run): kAvx512 where the CPU has
/// kAvx512Features, whose 32 vector registers hold states that x86-64's 16 spill to the
/// stack (EVEX code, no FMA: -ffp-contract=off, so the same bits), else kGeneric. There is no
/// AVX2 single-run kernel: VEX code alone gained at most 6 % (README "Speed").
inline LanesIsa BestKernelIsa() {
  return BestLanesIsa() == LanesIsa::kAvx512 ? LanesIsa::kAvx512 : LanesIsa::kGeneric;
}
/// `requested` (kGeneric or kAvx512), or the best for kBest. @throws std::invalid_argument for
/// kAvx2, or kAvx512 on a CPU without it.
inline LanesIsa ResolveKernelIsa(LanesIsa requested) {
  if (requested == LanesIsa::kBest) return BestKernelIsa();
  if (requested == LanesIsa::kAvx2)
    throw std::invalid_argument("SimOptions::kernel_isa: there is no AVX2 single-run kernel");
  if (requested == LanesIsa::kAvx512 && BestKernelIsa() != LanesIsa::kAvx512)
    throw std::invalid_argument(std::string("SimOptions::kernel_isa: this CPU has no ") +
                                kAvx512Features);
  return requested;
}
/// The width SimulateBatch and the studies use by default: one register of the CPU's best
/// instruction set, 8 lanes with AVX-512 (F, DQ and VL), 4 with AVX2, else 2. (Before
/// 2026-12-25 it was 4 on an AVX-512 CPU: 8 lanes ran slower than 4, as GCC 12 scalarised the
/// masks of Limit and the divergence test; README, "Batched lockstep simulation".)
inline int BestBatchWidth() { return RegisterLanes(BestLanesIsa()); }

namespace lanes {

/// B doubles (B = 2, 4 or 8), the mask a comparison of two of them yields (all bits set in a
/// lane where it holds), and B int32 (indices). (GCC drops a vector_size attribute on a
/// dependent alias template, hence one specialisation per width.)
template <int B>
struct VecOf;
template <>
struct VecOf<2> {
  typedef double type __attribute__((vector_size(16)));
  typedef std::int64_t mask __attribute__((vector_size(16)));
  typedef std::int32_t index __attribute__((vector_size(8)));
};
template <>
struct VecOf<4> {
  typedef double type __attribute__((vector_size(32)));
  typedef std::int64_t mask __attribute__((vector_size(32)));
  typedef std::int32_t index __attribute__((vector_size(16)));
};
template <>
struct VecOf<8> {
  typedef double type __attribute__((vector_size(64)));
  typedef std::int64_t mask __attribute__((vector_size(64)));
  typedef std::int32_t index __attribute__((vector_size(32)));
};
template <int B>
using Vec = typename VecOf<B>::type;
template <int B>
using Mask = typename VecOf<B>::mask;
template <int B>
using Index = typename VecOf<B>::index;

/// Every lane = v. (Not Vec{} + v: 0.0 + -0.0 is +0.0, and the plant's zero biases are -0.0.)
template <int B>
[[gnu::always_inline]] inline Vec<B> Splat(double v) {
  Vec<B> r;
  for (int j = 0; j < B; ++j) r[j] = v;
  return r;
}
/// Per lane: m ? a : b.
template <int B>
[[gnu::always_inline]] inline Vec<B> Select(Mask<B> m, Vec<B> a, Vec<B> b) {
  return m ? a : b;
}

}  // namespace lanes

/// The signals of LoopSignals, one lane vector each (defaults as LoopSignals').
template <int B>
struct SignalLanes {
  using V = lanes::Vec<B>;
  V nz{}, q{}, alpha{}, eI{};
  V eta{}, eta_rate{}, eta_hat{};
  V u_bl{}, u_c{}, u_cmd{};
  V nz_m{}, q_m{};
  V lambda_hat = lanes::Splat<B>(1.0);
  V theta[3] = {};
};

/// What LoopCore computes, for B lanes: the plant, the baseline, the real channel (order O), the
/// reference model and the projection, each lane with its own numbers, gathered from B loops
/// (CoreLanes::Gather in src/loop_lanes.h fills it from LoopCore's members).
template <int B>
struct CoreLanes {
  using V = lanes::Vec<B>;
  using M = lanes::Mask<B>;
  // ShortPeriodPlant: its coefficients and the products it forms once.
  V Za, one_plus_Zq, Ma, Mq, ze_lambda, me_lambda, nz_alpha, nz_eta, ze_bias, me_bias, nz_bias;
  V alpha_b, minus_two_Ma0;  // pitch break f(alpha) = (-2 Ma0) (alpha - alpha_b), alpha >= alpha_b
  M pitch_break;             // the break is on
  // BaselineController.
  V ky[3], kr;
  // InputChannel (companion form).
  V a[kMaxChannelOrder], c[kMaxChannelOrder];
  // ReferenceModel.
  V A_M[3][3], b[3], b_M[3], Pb[3];
  // Projection: |theta_i| <= theta_max_i, lambda_hat in [lambda_min, lambda_max].
  V theta_max[3], minus_theta_max[3], lambda_min, lambda_max;

  /// The numbers of B loops' cores (defined in src/loop_lanes.h, where LoopCore is complete).
  static CoreLanes Gather(const LoopCore* const* cores);

  /// ShortPeriodPlant::PitchBreak.
  [[gnu::always_inline]] V PitchBreak(V alpha) const {
    return lanes::Select<B>(pitch_break & (alpha >= alpha_b), minus_two_Ma0 * (alpha - alpha_b),
                            lanes::Splat<B>(0.0));
  }
  [[gnu::always_inline]] V AlphaRate(V alpha, V q, V eta) const {
    return ((Za * alpha + one_plus_Zq * q) + ze_bias) + ze_lambda * eta;
  }
  [[gnu::always_inline]] V PitchRate(V alpha, V q, V eta) const {
    return ((Ma * alpha + Mq * q + PitchBreak(alpha)) + me_bias) + me_lambda * eta;
  }
  [[gnu::always_inline]] V LoadFactor(V alpha, V eta) const {
    return (nz_alpha * alpha + nz_bias) + nz_eta * eta;
  }

  /// InputChannel::Output<N> and Derivatives<N> (N > 0), the same pairwise sums.
  template <int N>
  [[gnu::always_inline]] V ChannelOutput(const V* x) const {
    return PairwiseDot<N>(c, x);
  }
  template <int N>
  [[gnu::always_inline]] V ChannelDerivatives(const V* x, V u, V* dx) const {
    const V last = u - PairwiseDot<N>(a, x);
    V rate = c[N - 1] * last;
    if constexpr (N > 1) rate += PairwiseDot<N - 1>(c, x + 1);
    for (int i = 0; i + 1 < N; ++i) dx[i] = x[i + 1];
    dx[N - 1] = last;
    return rate;
  }

  /// LoopCore::Evaluate<O>.
  template <int O>
  [[gnu::always_inline]] void Evaluate(const V* x, V r, SignalLanes<B>* s) const {
    s->alpha = x[0];
    s->q = x[1];
    s->eI = x[2];
    s->eta = ChannelOutput<O>(x + 3);
    s->nz = LoadFactor(s->alpha, s->eta);
    const V kr_r = kr * r;
    s->u_bl = (ky[1] * s->q + ky[2] * s->eI + kr_r) + ky[0] * s->nz;
  }
  /// LoopCore::ModelOutput<O, kTied>.
  template <int O, bool kTied>
  [[gnu::always_inline]] V ModelOutput(const V* x, int model, const SignalLanes<B>* s) const {
    if constexpr (kTied) {
      return s->eta;
    } else {
      return ChannelOutput<O>(x + model);
    }
  }
  /// LoopCore::ModelDerivatives<O, kTied>.
  template <int O, bool kTied>
  [[gnu::always_inline]] void ModelDerivatives(const V* x, int model, V u_cmd, V* dx) const {
    if constexpr (!kTied) ChannelDerivatives<O>(x + model, u_cmd, dx + model);
  }
  /// LoopCore::Derivatives<O>.
  template <int O>
  [[gnu::always_inline]] void Derivatives(const V* x, V r, V u_real, SignalLanes<B>* s,
                                          V* dx) const {
    s->eta_rate = ChannelDerivatives<O>(x + 3, u_real, dx + 3);
    dx[0] = AlphaRate(x[0], x[1], s->eta);
    dx[1] = PitchRate(x[0], x[1], s->eta);
    dx[2] = r - s->nz;
  }

  /// (A_M y)_i as Eigen's Matrix3d * Vector3d forms it: rows 0 and 1 as (t0 + t1) + t2 (one
  /// packet of two rows, column by column), row 2 as t0 + (t1 + t2) (a scalar dot product).
  [[gnu::always_inline]] V RefProduct(int i, const V* y) const {
    const V t0 = A_M[i][0] * y[0], t1 = A_M[i][1] * y[1], t2 = A_M[i][2] * y[2];
    return i < 2 ? (t0 + t1) + t2 : t0 + (t1 + t2);
  }

  /// Projection::Limit: a derivative pointing out of [lo, hi] at its boundary is 0. As bounds
  /// on d, so that no two compares are combined: d is at most 0 where value >= hi (else at
  /// most +inf) and at least 0 where value <= lo (else at least -inf), each bound a compare and
  /// a select: Limit's result in every case (both boundaries at once, d = -0, a NaN value or
  /// d). GCC 12 scalarises two compares combined by & or | (or by nested selects of one value,
  /// which it folds into &) in a helper of the default target, even once it is inlined into the
  /// AVX-512 kernel (PitchBreak's stored mask & one compare is not): lane by lane, a vcomisd.
  [[gnu::always_inline]] static V Limit(V value, V d, V lo, V hi) {
    const V zero = lanes::Splat<B>(0.0);
    const V inf = lanes::Splat<B>(std::numeric_limits<double>::infinity());
    const V upper = lanes::Select<B>(value >= hi, zero, inf);
    const V below = lanes::Select<B>(upper < d, upper, d);
    const V lower = lanes::Select<B>(value <= lo, zero, -inf);
    return lanes::Select<B>(below < lower, lower, below);
  }
  /// std::clamp(v, lo, hi) as libstdc++ writes it: min(max(v, lo), hi), max(a, b) = a < b ? b : a
  /// and min(a, b) = b < a ? b : a (a NaN stays NaN).
  [[gnu::always_inline]] static V Clamp(V v, V lo, V hi) {
    const V m = lanes::Select<B>(v < lo, lo, v);
    return lanes::Select<B>(hi < m, hi, m);
  }
  /// Projection::Clip.
  [[gnu::always_inline]] void Clip(V* theta, V* lambda_hat) const {
    for (int i = 0; i < 3; ++i) theta[i] = Clamp(theta[i], minus_theta_max[i], theta_max[i]);
    *lambda_hat = Clamp(*lambda_hat, lambda_min, lambda_max);
  }

 private:
  template <int N>
  [[gnu::always_inline]] static V PairwiseDot(const V* a, const V* x) {
    if constexpr (N == 1) {
      return a[0] * x[0];
    } else {
      constexpr int kHalf = N / 2;
      return PairwiseDot<kHalf>(a, x) + PairwiseDot<N - kHalf>(a + kHalf, x + kHalf);
    }
  }
};

}  // namespace adaptune
