#include "adaptune/src/controllers/registry.h"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "adaptune/src/controllers/baseline.h"
#include "adaptune/src/controllers/l1.h"
#include "adaptune/src/controllers/l1_pwc.h"
#include "adaptune/src/controllers/mrac.h"
#include "adaptune/src/controllers/mrac_nohedge.h"

namespace adaptune {

const std::vector<ControllerInfo>& Controllers() {
  // One line per controller. The first three are the paper's (ControllerKind::kBaseline,
  // kMrac, kL1 name them); the others follow in the order they were added.
  static const std::vector<ControllerInfo> registry = {
      Register<controllers::Baseline>(), Register<controllers::Mrac>(),
      Register<controllers::L1>(),       Register<controllers::MracNoHedge>(),
      Register<controllers::L1Pwc>(),
  };
  return registry;
}

const ControllerInfo& Info(ControllerKind kind) {
  const auto& all = Controllers();
  if (kind.desired() || kind.id() >= static_cast<int>(all.size()))
    throw std::invalid_argument("no registered controller with id " + std::to_string(kind.id()));
  return all[kind.id()];
}

std::vector<ControllerKind> AllControllers() {
  std::vector<ControllerKind> out;
  for (size_t i = 0; i < Controllers().size(); ++i) out.emplace_back(static_cast<int>(i));
  return out;
}

std::vector<ControllerKind> TunableControllers() {
  std::vector<ControllerKind> out;
  const auto& all = Controllers();
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i].tunable()) out.emplace_back(static_cast<int>(i));
  return out;
}

std::string ControllerNames() {
  std::string s = "{desired";
  for (const auto& c : Controllers()) s += ", " + c.name;
  return s + "}";
}

ControllerKind ParseController(const std::string& name, const std::string& field) {
  if (name == "desired") return ControllerKind::kDesired;
  const auto& all = Controllers();
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i].name == name) return ControllerKind(static_cast<int>(i));
  throw ConfigError(field,
                    field + " = \"" + name + "\" violates " + field + " in " + ControllerNames());
}

const char* Name(ControllerKind kind) {
  if (kind.desired()) return "desired";
  return Info(kind).name.c_str();
}

bool IsAdaptive(ControllerKind kind) { return !kind.desired() && Info(kind).adaptive; }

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

LoopCore::LoopCore(const CaseConfig& cfg, const PlantParams& truth, double tau_s)
    : plant(truth),
      baseline(cfg.baseline),
      channel(InputChannel::FromParams(cfg.input)),
      ref(ReferenceModel::Build(cfg.design, cfg.plant.V / cfg.plant.g, cfg.baseline, cfg.Q0)),
      projection(cfg.projection),
      tau(tau_s) {}

}  // namespace adaptune
