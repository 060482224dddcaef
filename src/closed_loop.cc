#include "adaptune/src/closed_loop.h"

namespace adaptune {

PlantParams DesiredPlant(const CaseConfig& cfg) {
  PlantParams p = cfg.plant;
  p.coef = cfg.design;
  p.pitch_break = false;
  p.lambda = 1.0;
  p.eta_bias = 0.0;  // the desired response is the nominal loop: no disturbance
  return p;
}

ClosedLoop DesiredLoop(const CaseConfig& cfg) {
  return ClosedLoop(cfg, ControllerKind::kDesired, DesiredPlant(cfg), 0.0);
}

ClosedLoop::ClosedLoop(const CaseConfig& cfg, ControllerKind kind)
    : ClosedLoop(cfg, kind, kind.desired() ? DesiredPlant(cfg) : cfg.plant,
                 kind.desired() ? 0.0 : cfg.input.tau) {}

ClosedLoop::ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth,
                       double tau)
    : kind_(kind),
      // The desired loop is the baseline controller on its plant: the same kernel.
      impl_(Info(kind.desired() ? ControllerKind::kBaseline : kind).make(cfg, truth, tau)) {}

}  // namespace adaptune
