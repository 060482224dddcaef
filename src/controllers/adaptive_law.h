#pragma once
// The update laws that MRAC with hedging, MRAC without hedging and L1 share (docs/model.md
// sections 6-7), inline so that they fuse with the RK4 kernel. Their state block, at the
// controller offset c = 3 + channel order O:
//   [modelled channel (O), y_M (3: reference model or predictor), theta (3), lambda_hat (1)]
// followed by what a controller adds (L1's filter state u_L1).
#include <Eigen/Core>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/controllers/controller.h"

namespace adaptune::controllers {

/// Offsets of the adaptive block for channel order O (O = 0: the loop's order at run time).
struct AdaptiveLayout {
  int model, ref, theta, lambda, end;
  template <int O>
  static AdaptiveLayout For(const LoopCore& core) {
    const int c = core.ControllerOffset<O>();
    const int order = O > 0 ? O : core.channel.order();
    return {c, c + order, c + order + 3, c + order + 6, c + order + 7};
  }
  static constexpr int States(int order) { return order + 7; }
  /// The modelled channel's states, the first of the block.
  static constexpr int ModelStates(int order) { return order; }
};

/// theta = 0 and lambda_hat = 1 at trim; everything else 0.
inline void InitialAdaptive(double* xc, int order) { xc[order + 6] = 1.0; }

/// theta, lambda_hat, eta_hat (the modelled channel's output), the reference outputs and
/// u_c = (u_BL + theta' y*) / lambda_hat.
template <int O, bool kTied>
[[gnu::always_inline]] inline void EvaluateAdaptive(const LoopCore& core, const double* x, double r,
                                                    LoopSignals* s) {
  const AdaptiveLayout L = AdaptiveLayout::For<O>(core);
  const Eigen::Vector3d& ky = core.baseline.ky();
  const double kr_r = core.baseline.kr() * r;
  const double* th = x + L.theta;
  s->theta = Eigen::Vector3d(th[0], th[1], th[2]);
  s->lambda_hat = x[L.lambda];
  const double inv_lambda = 1.0 / s->lambda_hat;
  s->eta_hat = core.ModelOutput<O, kTied>(x, L.model, s);
  s->nz_m = x[L.ref];
  s->q_m = x[L.ref + 1];
  s->u_c = (((ky[1] + th[1]) * s->q + (ky[2] + th[2]) * s->eI + kr_r) + (ky[0] + th[0]) * s->nz) *
           inv_lambda;
}

/// How y_M moves: the hedged reference model (eq. 21, the control deficiency du = eta_hat -
/// u_c), the same with the hedge term scaled by a factor (a test hook), the reference model
/// without hedging, or the L1 predictor written literally (eq. 22).
enum class ReferenceForm { kHedged, kHedgedScaled, kUnhedged, kPredictor };

/// The derivatives of the modelled channel (driven by u_cmd), y_M, theta and lambda_hat:
///   theta'      = -Gamma (y* e'Pb + sigma_theta theta)
///   lambda_hat' =  gamma_lambda (eta_hat e'Pb - sigma_lambda (lambda_hat - 1))
/// with the projection of docs/model.md section 6 on both.
/// The form is a template parameter: a loop picks its instantiation once, when it is built
/// (a runtime branch per RK4 stage costs 6 % of the run). `hedge` is read by kHedgedScaled only.
template <int O, ReferenceForm kForm, bool kTied>
[[gnu::always_inline]] inline void AdaptiveDerivatives(const LoopCore& core,
                                                       const AdaptiveParams& a, double hedge,
                                                       const double* x, double r,
                                                       const LoopSignals* s, double* dx) {
  const AdaptiveLayout L = AdaptiveLayout::For<O>(core);
  const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
  core.ModelDerivatives<O, kTied>(x, L.model, s->u_cmd, dx);
  const Eigen::Vector3d y_m(x[L.ref], x[L.ref + 1], x[L.ref + 2]);
  const double lh = s->lambda_hat;
  const ReferenceModel& ref = core.ref;
  Eigen::Vector3d dy_m;
  if constexpr (kForm == ReferenceForm::kHedged) {
    dy_m = ref.A_M * y_m + ref.b_M * r + ref.b * (lh * (s->eta_hat - s->u_c));
  } else if constexpr (kForm == ReferenceForm::kHedgedScaled) {
    dy_m = ref.A_M * y_m + ref.b_M * r + ref.b * (hedge * (lh * (s->eta_hat - s->u_c)));
  } else if constexpr (kForm == ReferenceForm::kUnhedged) {
    dy_m = ref.A_M * y_m + ref.b_M * r;
  } else {
    dy_m = ref.A_M * y_m + ref.b_M * r +
           ref.b * (lh * s->eta_hat - (core.baseline.ky() + s->theta).dot(y_star) -
                    core.baseline.kr() * r);
  }
  for (int i = 0; i < 3; ++i) dx[L.ref + i] = dy_m[i];
  const double ePb = (y_star - y_m).dot(ref.Pb);
  for (int i = 0; i < 3; ++i) {
    const double d = -a.gamma[i] * (y_star[i] * ePb + a.sigma_theta * s->theta[i]);
    dx[L.theta + i] = core.projection.ThetaDerivative(i, s->theta[i], d);
  }
  const double dl = a.gamma_lambda * (s->eta_hat * ePb - a.sigma_lambda * (lh - 1.0));
  dx[L.lambda] = core.projection.LambdaDerivative(lh, dl);
}

/// After each step: theta and lambda_hat clipped into their projection sets.
template <int O>
[[gnu::always_inline]] inline void ProjectAdaptive(const LoopCore& core, double* x) {
  const AdaptiveLayout L = AdaptiveLayout::For<O>(core);
  core.projection.Clip(x + L.theta, x + L.lambda);
}

// ---- The same laws for B lanes (the batched kernel, src/lanes.h), operation by operation. ----

/// AdaptiveLayout for a channel of order O > 0, at compile time.
template <int O>
struct AdaptiveLanesLayout {
  static constexpr int model = 3 + O, ref = model + O, theta = ref + 3, lambda = theta + 3,
                       end = lambda + 1;
};

/// AdaptiveParams of B lanes.
template <int B>
struct AdaptiveLanes {
  using V = lanes::Vec<B>;
  V minus_gamma[3], sigma_theta, gamma_lambda, sigma_lambda;
  static AdaptiveLanes Gather(const AdaptiveParams* const* p) {
    AdaptiveLanes a;
    for (int j = 0; j < B; ++j) {
      for (int i = 0; i < 3; ++i) a.minus_gamma[i][j] = -p[j]->gamma[i];
      a.sigma_theta[j] = p[j]->sigma_theta;
      a.gamma_lambda[j] = p[j]->gamma_lambda;
      a.sigma_lambda[j] = p[j]->sigma_lambda;
    }
    return a;
  }
};

/// EvaluateAdaptive for B lanes.
template <int O, bool kTied, int B>
[[gnu::always_inline]] inline void EvaluateAdaptiveLanes(const CoreLanes<B>& core,
                                                         const lanes::Vec<B>* x, lanes::Vec<B> r,
                                                         SignalLanes<B>* s) {
  using L = AdaptiveLanesLayout<O>;
  using V = lanes::Vec<B>;
  const V* ky = core.ky;
  const V kr_r = core.kr * r;
  const V* th = x + L::theta;
  for (int i = 0; i < 3; ++i) s->theta[i] = th[i];
  s->lambda_hat = x[L::lambda];
  const V inv_lambda = 1.0 / s->lambda_hat;
  s->eta_hat = core.template ModelOutput<O, kTied>(x, L::model, s);
  s->nz_m = x[L::ref];
  s->q_m = x[L::ref + 1];
  s->u_c = (((ky[1] + th[1]) * s->q + (ky[2] + th[2]) * s->eI + kr_r) + (ky[0] + th[0]) * s->nz) *
           inv_lambda;
}

/// AdaptiveDerivatives for B lanes. The 3-vector expressions are written as Eigen evaluates
/// them for Vector3d: a dot product as (x0 y0 + x1 y1) + x2 y2, A_M y as CoreLanes::RefProduct,
/// and a sum of vector terms left to right.
template <int O, ReferenceForm kForm, bool kTied, int B>
[[gnu::always_inline]] inline void AdaptiveDerivativesLanes(
    const CoreLanes<B>& core, const AdaptiveLanes<B>& a, lanes::Vec<B> hedge,
    const lanes::Vec<B>* x, lanes::Vec<B> r, const SignalLanes<B>* s, lanes::Vec<B>* dx) {
  using L = AdaptiveLanesLayout<O>;
  using V = lanes::Vec<B>;
  const V y_star[3] = {s->nz, s->q, s->eI};
  core.template ModelDerivatives<O, kTied>(x, L::model, s->u_cmd, dx);
  const V* y_m = x + L::ref;
  const V lh = s->lambda_hat;
  for (int i = 0; i < 3; ++i) {
    const V base = core.RefProduct(i, y_m) + core.b_M[i] * r;
    if constexpr (kForm == ReferenceForm::kHedged) {
      dx[L::ref + i] = base + core.b[i] * (lh * (s->eta_hat - s->u_c));
    } else if constexpr (kForm == ReferenceForm::kHedgedScaled) {
      dx[L::ref + i] = base + core.b[i] * (hedge * (lh * (s->eta_hat - s->u_c)));
    } else if constexpr (kForm == ReferenceForm::kUnhedged) {
      dx[L::ref + i] = base;
    } else {
      const V dot =
          ((core.ky[0] + s->theta[0]) * y_star[0] + (core.ky[1] + s->theta[1]) * y_star[1]) +
          (core.ky[2] + s->theta[2]) * y_star[2];
      dx[L::ref + i] = base + core.b[i] * (lh * s->eta_hat - dot - core.kr * r);
    }
  }
  const V ePb = ((y_star[0] - y_m[0]) * core.Pb[0] + (y_star[1] - y_m[1]) * core.Pb[1]) +
                (y_star[2] - y_m[2]) * core.Pb[2];
  for (int i = 0; i < 3; ++i) {
    const V d = a.minus_gamma[i] * (y_star[i] * ePb + a.sigma_theta * s->theta[i]);
    dx[L::theta + i] =
        CoreLanes<B>::Limit(s->theta[i], d, core.minus_theta_max[i], core.theta_max[i]);
  }
  const V dl = a.gamma_lambda * (s->eta_hat * ePb - a.sigma_lambda * (lh - 1.0));
  dx[L::lambda] = CoreLanes<B>::Limit(lh, dl, core.lambda_min, core.lambda_max);
}

/// ProjectAdaptive for B lanes.
template <int O, int B>
[[gnu::always_inline]] inline void ProjectAdaptiveLanes(const CoreLanes<B>& core,
                                                        lanes::Vec<B>* x) {
  using L = AdaptiveLanesLayout<O>;
  core.Clip(x + L::theta, x + L::lambda);
}

/// The tunable gains of a law whose config section is `section`: Gamma (log, [1e-9, 1e-3]:
/// the theta leakage Gamma_i sigma_theta dt must stay below about 2.7 for RK4) and
/// gamma_lambda (log, [1e-6, 10]).
inline std::vector<GeneDefault> AdaptiveGenes(const std::string& section) {
  return {{"G_nz", section + ".gamma[0]", 1e-9, 1e-3, true},
          {"G_q", section + ".gamma[1]", 1e-9, 1e-3, true},
          {"G_eI", section + ".gamma[2]", 1e-9, 1e-3, true},
          {"gamma_lambda", section + ".gamma_lambda", 1e-6, 1e1, true}};
}

/// The field of AdaptiveParams behind `path` (`<section>.gamma[i]`, `<section>.gamma_lambda`),
/// or nullptr.
inline double* AdaptiveGain(AdaptiveParams* p, const std::string& section,
                            const std::string& path) {
  for (int i = 0; i < 3; ++i)
    if (path == section + ".gamma[" + std::to_string(i) + "]") return &p->gamma[i];
  if (path == section + ".gamma_lambda") return &p->gamma_lambda;
  return nullptr;
}

}  // namespace adaptune::controllers
