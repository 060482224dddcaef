#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "src/baseline.h"
#include "src/config.h"
#include "src/input_channel.h"
#include "src/plant.h"
#include "src/reference_model.h"

namespace adaptune {

/// Which controller closes the loop. kDesired is the baseline on the nominal design plant
/// without pitch break, lambda = 1 and tau = 0 (MODEL.md section 4).
enum class ControllerKind { kDesired, kBaseline, kMrac, kL1 };

/// @throws ConfigError naming `field` unless `name` is desired, baseline, mrac or l1.
ControllerKind ParseController(const std::string& name, const std::string& field = "--controller");
const char* Name(ControllerKind kind);
/// Parses a comma-separated list of controller names (`desired,baseline`), each at most once.
/// @throws ConfigError naming `field` for an unknown, repeated or missing name.
std::vector<ControllerKind> ParseControllers(const std::string& list, const std::string& field);
constexpr bool IsAdaptive(ControllerKind k) {
  return k == ControllerKind::kMrac || k == ControllerKind::kL1;
}

inline constexpr int kMaxStates = 48;
/// The stacked closed-loop state, as a Drake Diagram stacks its systems' states:
/// [alpha, q, eI, real channel, (modelled channel, yM, theta, lambda_hat, (u_L1))].
using State = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStates, 1>;

/// Every signal of one evaluation of the loop.
struct LoopSignals {
  double nz = 0, q = 0, alpha = 0, eI = 0;
  double eta = 0, eta_rate = 0, eta_hat = 0;
  double u_bl = 0, u_c = 0, u_cmd = 0;
  double nz_m = 0, q_m = 0;  // reference model / predictor outputs
  double lambda_hat = 1.0;
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();
};

/// Where each subsystem's states sit in the stacked state vector (-1: absent).
struct StateLayout {
  int channel = 3, model = -1, ref = -1, theta = -1, lambda = -1, ul1 = -1, size = 0;
};
/// The layout of the loop of `kind` with an input channel of order `channel_order`.
constexpr StateLayout MakeLayout(ControllerKind kind, int channel_order) {
  StateLayout l;
  l.size = 3 + channel_order;
  if (IsAdaptive(kind)) {
    l.model = l.size;
    l.ref = l.model + channel_order;
    l.theta = l.ref + 3;
    l.lambda = l.theta + 3;
    l.size = l.lambda + 1;
    if (kind == ControllerKind::kL1) l.ul1 = l.size++;
  }
  return l;
}

static_assert(MakeLayout(ControllerKind::kL1, kMaxChannelOrder).size <= kMaxStates,
              "State must hold the largest loop");

/// The closed loop of one controller with the plant and the input channel. Immutable and
/// thread-safe: the state lives in the caller's vector.
///
/// Evaluate, Derivatives and Project are templates on the controller kind K and the channel
/// order O (O = 0: the order of this loop's channel, chosen at run time) so that the simulator
/// can instantiate one straight-line kernel per (K, O), as Drake's systems are templated on their
/// scalar type. K must be kind(), except that the desired loop runs as kBaseline (the same
/// controller and layout; only the plant's numbers differ); O must be 0 or channel().order().
class ClosedLoop {
 public:
  /// The loop of `kind` on the case's true plant with the case's pure delay.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind);
  /// The loop of `kind` on `truth` with pure delay `tau`; design model and gains from cfg.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth, double tau);

  ControllerKind kind() const { return kind_; }
  int num_states() const { return layout_.size; }
  const StateLayout& layout() const { return layout_; }
  double tau() const { return tau_; }
  const ShortPeriodPlant& plant() const { return plant_; }
  const ReferenceModel& reference() const { return ref_; }
  const InputChannel& channel() const { return channel_; }

  State InitialState() const;
  /// Signals at state x and command r (everything except eta_rate).
  template <ControllerKind K, int O>
  void Evaluate(const double* x, double r, LoopSignals* s) const;
  /// State derivatives; `u_real` is the input to the real channel (u_cmd when tau = 0, the
  /// delayed record otherwise). Fills s->eta_rate.
  template <ControllerKind K, int O>
  void Derivatives(const double* x, double r, double u_real, LoopSignals* s, double* dx) const;
  /// Clips the adaptive parameters into their projection sets.
  template <ControllerKind K, int O>
  void Project(double* x) const;

 private:
  template <ControllerKind K, int O>
  StateLayout Layout() const {
    if constexpr (O > 0) {
      constexpr StateLayout kLayout = MakeLayout(K, O);
      return kLayout;
    } else {
      return layout_;
    }
  }

  ControllerKind kind_;
  ShortPeriodPlant plant_;
  BaselineController baseline_;
  InputChannel channel_;
  ReferenceModel ref_;
  AdaptiveParams adapt_;
  double k_ = 0.0;
  PredictorForm form_ = PredictorForm::kHedged;
  Projection projection_;
  double tau_;
  StateLayout layout_;
};

// The functions of the RK4 inner loop are inline so that they fuse with the integrator. Sums
// are ordered so that the terms known from the state alone come first and the one that
// depends on this stage's nz last: x -> eta -> nz -> u_cmd -> channel derivative is the
// chain that bounds the speed of a step.
template <ControllerKind K, int O>
[[gnu::always_inline]] inline void ClosedLoop::Evaluate(const double* x, double r,
                                                        LoopSignals* s) const {
  const StateLayout L = Layout<K, O>();
  s->alpha = x[0];
  s->q = x[1];
  s->eI = x[2];
  s->eta = channel_.Output<O>(x + L.channel);
  s->nz = plant_.LoadFactor(s->alpha, s->eta);
  const Eigen::Vector3d& ky = baseline_.ky();
  const double kr_r = baseline_.kr() * r;
  s->u_bl = (ky[1] * s->q + ky[2] * s->eI + kr_r) + ky[0] * s->nz;
  if constexpr (!IsAdaptive(K)) {
    s->u_c = s->u_cmd = s->u_bl;
    s->eta_hat = s->eta;
    s->nz_m = s->q_m = 0.0;
    return;
  }
  const double* th = x + L.theta;
  s->theta = Eigen::Vector3d(th[0], th[1], th[2]);
  s->lambda_hat = x[L.lambda];
  const double inv_lambda = 1.0 / s->lambda_hat;
  s->eta_hat = channel_.Output<O>(x + L.model);
  s->nz_m = x[L.ref];
  s->q_m = x[L.ref + 1];
  // u_c = (u_BL + theta' y*) / lambda_hat.
  s->u_c = (((ky[1] + th[1]) * s->q + (ky[2] + th[2]) * s->eI + kr_r) + (ky[0] + th[0]) * s->nz) *
           inv_lambda;
  if constexpr (K == ControllerKind::kMrac) {
    s->u_cmd = s->u_c;
  } else {
    s->u_cmd = x[L.ul1];
  }
}

template <ControllerKind K, int O>
[[gnu::always_inline]] inline void ClosedLoop::Derivatives(const double* x, double r, double u_real,
                                                           LoopSignals* s, double* dx) const {
  const StateLayout L = Layout<K, O>();
  s->eta_rate = channel_.Derivatives<O>(x + L.channel, u_real, dx + L.channel);
  dx[0] = plant_.AlphaRate(x[0], x[1], s->eta);
  dx[1] = plant_.PitchRate(x[0], x[1], s->eta);
  dx[2] = BaselineController::IntegratorDerivative(r, s->nz);
  if constexpr (IsAdaptive(K)) {
    const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
    channel_.Derivatives<O>(x + L.model, s->u_cmd, dx + L.model);
    const Eigen::Vector3d y_m(x[L.ref], x[L.ref + 1], x[L.ref + 2]);
    const double lh = s->lambda_hat;
    Eigen::Vector3d dy_m;
    if (K == ControllerKind::kMrac || form_ == PredictorForm::kHedged) {
      // Hedged reference model (eq. 21): the control deficiency du = eta_hat - u_c.
      dy_m = ref_.A_M * y_m + ref_.b_M * r + ref_.b * (lh * (s->eta_hat - s->u_c));
    } else {
      // The L1 predictor written literally (eq. 22).
      dy_m =
          ref_.A_M * y_m + ref_.b_M * r +
          ref_.b * (lh * s->eta_hat - (baseline_.ky() + s->theta).dot(y_star) - baseline_.kr() * r);
    }
    for (int i = 0; i < 3; ++i) dx[L.ref + i] = dy_m[i];
    const double ePb = (y_star - y_m).dot(ref_.Pb);
    for (int i = 0; i < 3; ++i) {
      const double d = -adapt_.gamma[i] * (y_star[i] * ePb + adapt_.sigma_theta * s->theta[i]);
      dx[L.theta + i] = projection_.ThetaDerivative(i, s->theta[i], d);
    }
    const double dl = adapt_.gamma_lambda * (s->eta_hat * ePb - adapt_.sigma_lambda * (lh - 1.0));
    dx[L.lambda] = projection_.LambdaDerivative(lh, dl);
    if constexpr (K == ControllerKind::kL1) {
      dx[L.ul1] = -k_ * (lh * x[L.ul1] - (s->u_bl + s->theta.dot(y_star)));
    }
  }
}

template <ControllerKind K, int O>
[[gnu::always_inline]] inline void ClosedLoop::Project(double* x) const {
  if constexpr (IsAdaptive(K)) {
    const StateLayout L = Layout<K, O>();
    projection_.Clip(x + L.theta, x + L.lambda);
  }
}

/// The plant of the desired loop: design coefficients, no pitch break, lambda = 1.
PlantParams DesiredPlant(const CaseConfig& cfg);
/// The desired loop itself (baseline on DesiredPlant, tau = 0).
ClosedLoop DesiredLoop(const CaseConfig& cfg);

}  // namespace adaptune
