#include "src/closed_loop.h"

namespace adaptune {

ControllerKind ParseController(const std::string& name, const std::string& field) {
  if (name == "desired") return ControllerKind::kDesired;
  if (name == "baseline") return ControllerKind::kBaseline;
  if (name == "mrac") return ControllerKind::kMrac;
  if (name == "l1") return ControllerKind::kL1;
  throw ConfigError(
      field, field + " = \"" + name + "\" violates " + field + " in {desired, baseline, mrac, l1}");
}

const char* Name(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kDesired:
      return "desired";
    case ControllerKind::kBaseline:
      return "baseline";
    case ControllerKind::kMrac:
      return "mrac";
    case ControllerKind::kL1:
      return "l1";
  }
  return "?";
}

PlantParams DesiredPlant(const CaseConfig& cfg) {
  PlantParams p = cfg.plant;
  p.coef = cfg.design;
  p.pitch_break = false;
  p.lambda = 1.0;
  return p;
}

ClosedLoop DesiredLoop(const CaseConfig& cfg) {
  return ClosedLoop(cfg, ControllerKind::kDesired, DesiredPlant(cfg), 0.0);
}

ClosedLoop::ClosedLoop(const CaseConfig& cfg, ControllerKind kind)
    : ClosedLoop(cfg, kind, kind == ControllerKind::kDesired ? DesiredPlant(cfg) : cfg.plant,
                 kind == ControllerKind::kDesired ? 0.0 : cfg.input.tau) {}

ClosedLoop::ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth,
                       double tau)
    : kind_(kind),
      plant_(truth),
      baseline_(cfg.baseline),
      channel_(InputChannel::FromParams(cfg.input)),
      ref_(ReferenceModel::Build(cfg.design, cfg.plant.V / cfg.plant.g, cfg.baseline, cfg.Q0)),
      projection_(cfg.projection),
      tau_(tau) {
  const int nc = channel_.order();
  i_ch_ = 3;
  n_ = 3 + nc;
  if (IsAdaptive(kind)) {
    i_model_ = n_;
    i_ref_ = i_model_ + nc;
    i_theta_ = i_ref_ + 3;
    i_lambda_ = i_theta_ + 3;
    n_ = i_lambda_ + 1;
    if (kind == ControllerKind::kMrac) {
      adapt_ = cfg.mrac;
    } else {
      adapt_ = cfg.l1.adapt;
      k_ = cfg.l1.k;
      form_ = cfg.l1.form;
      i_ul1_ = n_;
      n_ += 1;
    }
  }
}

State ClosedLoop::InitialState() const {
  State x = State::Zero();
  if (i_lambda_ >= 0) x[i_lambda_] = 1.0;
  return x;
}

void ClosedLoop::Evaluate(const State& x, double r, LoopSignals* s) const {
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

void ClosedLoop::Derivatives(const State& x, double r, double u_real, LoopSignals* s,
                             State* dx) const {
  dx->setZero();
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

void ClosedLoop::Project(State* x) const {
  if (i_theta_ < 0) return;
  projection_.Clip(x->data() + i_theta_, x->data() + i_lambda_);
}

}  // namespace adaptune
