#pragma once
// The registered controllers. Adding one: its file pair under src/controllers/ (a type that
// satisfies LoopController, see controller.h) and its <name>_lanes.cc instantiating the batched
// kernel's Loop<C>::RunLanes (src/loop_lanes.h; with C::Lanes<B> the lanes run in lockstep,
// without it one by one), its test, its config section, and one line in
// registry.cc. Everything that lists controllers (the CLI's --controller, the tuner, map, frf,
// reproduce, the report) reads this registry.
#include <any>
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/config.h"
#include "adaptune/src/controllers/controller.h"

namespace adaptune {

struct SimulationResult;
struct SimOptions;

/// Which loop to close: a registered controller (its index in the registry), or the desired
/// loop (the baseline on the nominal design plant without pitch break, lambda = 1 and tau = 0,
/// docs/model.md section 4), which is a loop factory and not a controller of its own.
class ControllerKind {
 public:
  constexpr ControllerKind() = default;
  constexpr explicit ControllerKind(int id) : id_(id) {}
  constexpr int id() const { return id_; }
  constexpr bool desired() const { return id_ < 0; }
  friend constexpr bool operator==(ControllerKind, ControllerKind) = default;
  friend constexpr bool operator<(ControllerKind a, ControllerKind b) { return a.id_ < b.id_; }
  static const ControllerKind kDesired, kBaseline, kMrac, kL1;

 private:
  int id_ = -1;
};
// The paper's three controllers are the first entries of the registry (checked there).
inline constexpr ControllerKind ControllerKind::kDesired{-1};
inline constexpr ControllerKind ControllerKind::kBaseline{0};
inline constexpr ControllerKind ControllerKind::kMrac{1};
inline constexpr ControllerKind ControllerKind::kL1{2};

/// A closed loop of one controller, built for a truth plant and a pure delay. Immutable and
/// thread-safe: Run keeps its state on the stack.
class LoopBase {
 public:
  virtual ~LoopBase() = default;
  /// Fixed-step RK4 over the command samples (simulator.h); one indirect call per run.
  virtual SimulationResult Run(const std::vector<double>& r, const SimOptions& opt) const = 0;
  virtual const LoopCore& core() const = 0;
  virtual int num_states() const = 0;
  /// Runs loops[i] over the command samples *r[i] into out[i], i < n, in lockstep lanes of
  /// `width` (1, 2, 4 or 8) where this loop's type has a batched kernel (src/lanes.h) and the
  /// channel order is 3..7, else one by one; out[i] is what loops[i]->Run(*r[i], opt) returns,
  /// bit for bit. Every loops[i] must be BatchesWith this loop. This default runs them one by one.
  virtual void RunLanes(const LoopBase* const* loops, const std::vector<double>* const* r, int n,
                        int width, const SimOptions& opt, SimulationResult* out) const;
  /// Whether `other` can share lanes with this loop: the same kernel (controller type and form)
  /// and channel order, and both tied or both untied (a pure delay, or !opt.tie_model_channel).
  bool BatchesWith(const LoopBase& other, const SimOptions& opt) const;
  /// The loop runs the tied kernel (no pure delay and opt.tie_model_channel).
  bool Tied(const SimOptions& opt) const;
};

/// What the registry knows of one controller, type-erased (the functions are C's statics).
struct ControllerInfo {
  std::string name;
  std::string description;
  std::string section;  // config section, "" for none
  bool adaptive = false;
  std::vector<GeneDefault> genes;  // empty: not tunable
  std::any (*read)(JsonReader r) = nullptr;
  Json (*to_json)(const std::any& params) = nullptr;
  double* (*gain)(std::any* params, const std::string& path) = nullptr;
  std::shared_ptr<const LoopBase> (*make)(const CaseConfig& cfg, const PlantParams& truth,
                                          double tau) = nullptr;
  bool tunable() const { return !genes.empty(); }
};

/// Every registered controller, in registry order (index = ControllerKind::id()).
const std::vector<ControllerInfo>& Controllers();
/// @throws std::invalid_argument for the desired kind or an id outside the registry.
const ControllerInfo& Info(ControllerKind kind);
/// Every registered controller, in registry order (the desired loop is not one).
std::vector<ControllerKind> AllControllers();
/// The registered controllers that have tunable gains, in registry order.
std::vector<ControllerKind> TunableControllers();

/// "desired" or the registered name. @throws ConfigError naming `field` otherwise.
ControllerKind ParseController(const std::string& name, const std::string& field = "--controller");
const char* Name(ControllerKind kind);
/// "{desired, baseline, mrac, ...}": what ParseController accepts.
std::string ControllerNames();
/// Parses a comma-separated list of controller names (`desired,baseline`), each at most once.
/// @throws ConfigError naming `field` for an unknown, repeated or missing name.
std::vector<ControllerKind> ParseControllers(const std::string& list, const std::string& field);
/// Has adaptive states (theta, lambda_hat or the like): false for desired and baseline.
bool IsAdaptive(ControllerKind kind);

/// The parsed config section of controller C (from CaseConfig::controllers).
template <class C>
const typename C::Params& ParamsOf(const CaseConfig& cfg) {
  return std::any_cast<const typename C::Params&>(
      cfg.controllers.at(ParseController(std::string(C::kName), "controller").id()));
}
template <class C>
typename C::Params& ParamsOf(CaseConfig* cfg) {
  return std::any_cast<typename C::Params&>(
      cfg->controllers.at(ParseController(std::string(C::kName), "controller").id()));
}

/// The loop of controller type C; defined in src/loop_kernel.h and instantiated in C's own .cc
/// file (explicitly, or through C::Make).
template <LoopController C>
std::shared_ptr<const LoopBase> MakeLoop(const CaseConfig& cfg, const PlantParams& truth,
                                         double tau);

template <LoopController C>
ControllerInfo Register() {
  ControllerInfo i;
  i.name = C::kName;
  i.description = C::kDescription;
  i.section = C::kSection;
  i.adaptive = C::kAdaptive;
  i.genes = C::Genes();
  i.read = [](JsonReader r) { return std::any(C::Read(std::move(r))); };
  i.to_json = [](const std::any& p) {
    return C::ToJson(std::any_cast<const typename C::Params&>(p));
  };
  i.gain = [](std::any* p, const std::string& path) {
    return C::Gain(&std::any_cast<typename C::Params&>(*p), path);
  };
  // A controller whose kernel has variants (a form chosen by its parameters) picks one itself.
  if constexpr (requires { &C::Make; })
    i.make = &C::Make;
  else
    i.make = &MakeLoop<C>;
  return i;
}

}  // namespace adaptune
