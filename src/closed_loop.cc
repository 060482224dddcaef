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
  State x = State::Zero(n_);
  if (i_lambda_ >= 0) x[i_lambda_] = 1.0;
  return x;
}

void ClosedLoop::Project(State* x) const {
  if (i_theta_ < 0) return;
  projection_.Clip(x->data() + i_theta_, x->data() + i_lambda_);
}

}  // namespace adaptune
