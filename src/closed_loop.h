#pragma once
#include <Eigen/Core>
#include <string>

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
inline bool IsAdaptive(ControllerKind k) {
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

/// The closed loop of one controller with the plant and the input channel. Immutable and
/// thread-safe: the state lives in the caller's vector.
class ClosedLoop {
 public:
  /// The loop of `kind` on the case's true plant with the case's pure delay.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind);
  /// The loop of `kind` on `truth` with pure delay `tau`; design model and gains from cfg.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth, double tau);

  ControllerKind kind() const { return kind_; }
  int num_states() const { return n_; }
  double tau() const { return tau_; }
  const ShortPeriodPlant& plant() const { return plant_; }
  const ReferenceModel& reference() const { return ref_; }
  const InputChannel& channel() const { return channel_; }

  State InitialState() const;
  /// Signals at state x and command r (everything except eta_rate).
  void Evaluate(const State& x, double r, LoopSignals* s) const;
  /// State derivatives; `u_real` is the input to the real channel (u_cmd when tau = 0, the
  /// delayed record otherwise). Fills s->eta_rate.
  void Derivatives(const State& x, double r, double u_real, LoopSignals* s, State* dx) const;
  /// Clips the adaptive parameters into their projection sets.
  void Project(State* x) const;

 private:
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
  // Offsets into the state vector.
  int i_ch_ = 3, i_model_ = -1, i_ref_ = -1, i_theta_ = -1, i_lambda_ = -1, i_ul1_ = -1, n_ = 0;
};

// The two functions of the RK4 inner loop are inline so that they fuse with the integrator.
[[gnu::always_inline]] inline void ClosedLoop::Evaluate(const State& x, double r,
                                                        LoopSignals* s) const {
  const Eigen::Vector2d xp(x[0], x[1]);
  s->alpha = x[0];
  s->q = x[1];
  s->eI = x[2];
  s->eta = channel_.Output(x.data() + i_ch_);
  s->nz = plant_.LoadFactor(xp, s->eta);
  const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
  s->u_bl = baseline_.Control(y_star, r);
  if (!IsAdaptive(kind_)) {
    s->u_c = s->u_cmd = s->u_bl;
    s->eta_hat = s->eta;
    s->nz_m = s->q_m = 0.0;
    return;
  }
  s->theta = x.segment<3>(i_theta_);
  s->lambda_hat = x[i_lambda_];
  s->eta_hat = channel_.Output(x.data() + i_model_);
  s->nz_m = x[i_ref_];
  s->q_m = x[i_ref_ + 1];
  s->u_c = (s->u_bl + s->theta.dot(y_star)) / s->lambda_hat;
  s->u_cmd = kind_ == ControllerKind::kMrac ? s->u_c : x[i_ul1_];
}

[[gnu::always_inline]] inline void ClosedLoop::Derivatives(const State& x, double r, double u_real,
                                                           LoopSignals* s, State* dx) const {
  dx->resize(n_);
  const Eigen::Vector2d xp(x[0], x[1]);
  s->eta_rate = channel_.Derivatives(x.data() + i_ch_, u_real, dx->data() + i_ch_);
  dx->head<2>() = plant_.Derivatives(xp, s->eta);
  (*dx)[2] = BaselineController::IntegratorDerivative(r, s->nz);
  if (!IsAdaptive(kind_)) return;

  const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
  channel_.Derivatives(x.data() + i_model_, s->u_cmd, dx->data() + i_model_);
  const Eigen::Vector3d y_m = x.segment<3>(i_ref_);
  const double lh = s->lambda_hat;
  if (form_ == PredictorForm::kHedged || kind_ == ControllerKind::kMrac) {
    // Hedged reference model (eq. 21): the control deficiency du = eta_hat - u_c.
    dx->segment<3>(i_ref_) = ref_.A_M * y_m + ref_.b_M * r + ref_.b * (lh * (s->eta_hat - s->u_c));
  } else {
    // The L1 predictor written literally (eq. 22).
    dx->segment<3>(i_ref_) =
        ref_.A_M * y_m + ref_.b_M * r +
        ref_.b * (lh * s->eta_hat - (baseline_.ky() + s->theta).dot(y_star) - baseline_.kr() * r);
  }
  const double ePb = (y_star - y_m).dot(ref_.Pb);
  for (int i = 0; i < 3; ++i) {
    const double d = -adapt_.gamma[i] * (y_star[i] * ePb + adapt_.sigma * s->theta[i]);
    (*dx)[i_theta_ + i] = projection_.ThetaDerivative(i, s->theta[i], d);
  }
  const double dl = adapt_.gamma_lambda * (s->eta_hat * ePb - adapt_.sigma * (lh - 1.0));
  (*dx)[i_lambda_] = projection_.LambdaDerivative(lh, dl);
  if (kind_ == ControllerKind::kL1) {
    (*dx)[i_ul1_] = -k_ * (lh * x[i_ul1_] - (s->u_bl + s->theta.dot(y_star)));
  }
}

/// The plant of the desired loop: design coefficients, no pitch break, lambda = 1.
PlantParams DesiredPlant(const CaseConfig& cfg);
/// The desired loop itself (baseline on DesiredPlant, tau = 0).
ClosedLoop DesiredLoop(const CaseConfig& cfg);

}  // namespace adaptune
