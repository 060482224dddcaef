#include "src/closed_loop.h"

#include <algorithm>
#include <sstream>

namespace adaptune {

ControllerKind ParseController(const std::string& name, const std::string& field) {
  if (name == "desired") return ControllerKind::kDesired;
  if (name == "baseline") return ControllerKind::kBaseline;
  if (name == "mrac") return ControllerKind::kMrac;
  if (name == "l1") return ControllerKind::kL1;
  throw ConfigError(
      field, field + " = \"" + name + "\" violates " + field + " in {desired, baseline, mrac, l1}");
}

std::vector<ControllerKind> ParseControllers(const std::string& list, const std::string& field) {
  std::vector<ControllerKind> out;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    const ControllerKind k = ParseController(name, field);
    if (std::find(out.begin(), out.end(), k) != out.end())
      throw ConfigError(field, field + ": \"" + name + "\" given twice");
    out.push_back(k);
  }
  // A trailing comma names an empty controller, as in the middle of the list.
  if (!list.empty() && list.back() == ',') ParseController("", field);
  if (out.empty()) throw ConfigError(field, field + ": no controller given");
  return out;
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
  layout_ = MakeLayout(kind, channel_.order());
  if (kind == ControllerKind::kMrac) adapt_ = cfg.mrac;
  if (kind == ControllerKind::kL1) {
    adapt_ = cfg.l1.adapt;
    k_ = cfg.l1.k;
    form_ = cfg.l1.form;
  }
}

State ClosedLoop::InitialState() const {
  State x = State::Zero(layout_.size);
  if (layout_.lambda >= 0) x[layout_.lambda] = 1.0;
  return x;
}

}  // namespace adaptune
