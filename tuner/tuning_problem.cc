#include "adaptune/tuner/tuning_problem.h"

#include <oneapi/tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/src/simulate_in_tasks.h"

namespace adaptune::tuner {

std::vector<std::string> TunablePaths(ControllerKind kind) {
  std::vector<std::string> paths;
  if (kind.desired()) return paths;
  for (const GeneDefault& g : Info(kind).genes) paths.push_back(g.path);
  return paths;
}

std::vector<GeneSpec> DefaultGenes(ControllerKind kind) {
  std::vector<GeneSpec> out;
  for (const GeneDefault& g : Info(kind).genes)
    out.push_back({g.name, g.path, g.lower, g.upper, g.log, true});
  return out;
}

namespace {

// The struct field behind a tunable path: the controller whose config section is the path's
// first component declares it.
double* Field(CaseConfig* c, const std::string& path) {
  const std::string section = path.substr(0, path.find_first_of(".["));
  const auto& all = Controllers();
  for (size_t i = 0; i < all.size(); ++i)
    if (!all[i].section.empty() && all[i].section == section)
      if (double* f = all[i].gain(&c->controllers.at(i), path)) return f;
  throw std::invalid_argument("not a tunable gain: " + path);
}

}  // namespace

double GetGain(const CaseConfig& cfg, const std::string& path) {
  return *Field(const_cast<CaseConfig*>(&cfg), path);
}

void SetGain(CaseConfig* cfg, const std::string& path, double value) { *Field(cfg, path) = value; }

std::vector<GeneSpec> ReadGenes(const Json& j, ControllerKind kind, const std::string& prefix) {
  RequireThat(j.is_array() && !j.empty(), prefix, "expected a non-empty array of genes");
  const std::vector<std::string> allowed = TunablePaths(kind);
  std::string allowed_list;
  for (const auto& a : allowed) allowed_list += (allowed_list.empty() ? "" : ", ") + a;
  std::vector<GeneSpec> out;
  std::set<std::string> names, paths;
  for (size_t i = 0; i < j.size(); ++i) {
    JsonReader r(j[i], prefix + "[" + std::to_string(i) + "]");
    GeneSpec g;
    g.name = r.String("name");
    RequireThat(!g.name.empty(), r.PathOf("name"), "must not be empty");
    RequireThat(names.insert(g.name).second, r.PathOf("name"),
                "\"" + g.name + "\" is used by another gene");
    g.path = r.String("path");
    RequireThat(std::find(allowed.begin(), allowed.end(), g.path) != allowed.end(),
                r.PathOf("path"),
                "\"" + g.path + "\" violates " + r.PathOf("path") + " in {" + allowed_list + "}");
    RequireThat(paths.insert(g.path).second, r.PathOf("path"),
                "\"" + g.path + "\" is tuned by another gene");
    g.lower = r.Number("lower");
    g.upper = r.Number("upper");
    g.log = r.Choice("scale", {"log", "linear"}) == "log";
    g.tune = r.Bool("tune");
    r.Finish();
    Require(g.lower < g.upper, r.PathOf("lower"), g.lower,
            r.PathOf("lower") + " < " + r.PathOf("upper") + " (= " + FormatNumber(g.upper) + ")");
    if (g.log)
      Require(g.lower > 0, r.PathOf("lower"), g.lower, r.PathOf("lower") + " > 0 (scale is log)");
    // The bounds must respect the field's own rule (gamma >= 0, k > 0).
    if (g.path.ends_with(".k"))
      Require(g.lower > 0, r.PathOf("lower"), g.lower, r.PathOf("lower") + " > 0 (l1.k > 0)");
    else
      Require(g.lower >= 0, r.PathOf("lower"), g.lower,
              r.PathOf("lower") + " >= 0 (" + g.path + " >= 0)");
    out.push_back(g);
  }
  return out;
}

Json ToJson(const GeneSpec& g) {
  return Json{{"name", g.name},
              {"path", g.path},
              {"lower", g.lower},
              {"upper", g.upper},
              {"scale", g.log ? "log" : "linear"},
              {"tune", g.tune}};
}

TuningProblem::TuningProblem(const CaseConfig& cfg, ControllerKind kind,
                             std::vector<GeneSpec> genes, double screen_scan_step)
    : base_(cfg),
      kind_(kind),
      screen_scan_step_(screen_scan_step > 0.0 ? screen_scan_step : cfg.tdm.scan_step) {
  RequireThat(!kind.desired() && Info(kind).tunable(), "--controller",
              std::string(adaptune::Name(kind)) + " has no tunable gains");
  for (auto& g : genes)
    if (g.tune) tuned_.push_back(g);
  RequireThat(!tuned_.empty(), std::string("tuner.genes.") + adaptune::Name(kind),
              "no gene has tune = true");
  // The JSON images are not needed by the simulations; emptying them makes the per-individual
  // copy a few hundred bytes of numbers.
  base_.resolved = Json();
  base_.tuner = base_.map = base_.frf = base_.report = Json::object();
  const std::vector<double> r =
      cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.sim.horizon, cfg.sim.dt));
  desired_ = RequireDesired(cfg, r);
  for (const auto& s : tuned_) {
    const double v = GetGain(base_, s.path);
    config_values_.push_back(v);
    config_genes_.push_back(s.log ? std::log10(v) : v);
  }
}

tuner::Bounds TuningProblem::Bounds() const {
  tuner::Bounds b;
  for (const auto& g : tuned_) {
    b.lower.push_back(g.log ? std::log10(g.lower) : g.lower);
    b.upper.push_back(g.log ? std::log10(g.upper) : g.upper);
  }
  return b;
}

std::string TuningProblem::Name() const {
  return std::string("tuning of ") + adaptune::Name(kind_) +
         " under tdm >= " + FormatNumber(base_.tdm.required) + " s (screened on a " +
         FormatNumber(screen_scan_step_) + " s scan)";
}

std::vector<std::string> TuningProblem::GeneNames() const {
  std::vector<std::string> n;
  for (const auto& g : tuned_) n.push_back(g.name);
  return n;
}

std::vector<std::string> TuningProblem::ExtraNames() const {
  return {"linf", "rms", "control", "margin_s", "diverged", "margin_runs"};
}

std::vector<double> TuningProblem::Decode(const Genes& genes) const {
  if (genes.size() != tuned_.size()) throw std::invalid_argument("wrong number of genes");
  std::vector<double> v(genes.size());
  for (size_t i = 0; i < genes.size(); ++i) {
    // 10^log10(v) need not give v back; the image of the config's own value decodes to it
    // exactly, so that the config's gains are scored (and written to tuned.json) as they are.
    // Likewise a gene clipped to a bound decodes to the bound as written in the config.
    const GeneSpec& g = tuned_[i];
    if (genes[i] == config_genes_[i])
      v[i] = config_values_[i];
    else if (g.log && genes[i] <= std::log10(g.lower))
      v[i] = g.lower;
    else if (g.log && genes[i] >= std::log10(g.upper))
      v[i] = g.upper;
    else
      v[i] = g.log ? std::pow(10.0, genes[i]) : genes[i];
  }
  return v;
}

Genes TuningProblem::ConfigGenes() const { return config_genes_; }

CaseConfig TuningProblem::Apply(const Genes& genes) const {
  CaseConfig c = base_;
  ApplyTo(&c, genes);
  return c;
}

void TuningProblem::ApplyTo(CaseConfig* cfg, const Genes& genes) const {
  const std::vector<double> v = Decode(genes);
  for (size_t i = 0; i < v.size(); ++i) SetGain(cfg, tuned_[i].path, v[i]);
}

Json TuningProblem::TunedConfig(const Json& resolved, const Genes& genes) const {
  Json j = resolved;
  const std::vector<double> v = Decode(genes);
  for (size_t i = 0; i < v.size(); ++i) SetPath(&j, tuned_[i].path, v[i]);
  return j;
}

std::vector<std::string> TuningProblem::AtBound(const Genes& genes) const {
  const tuner::Bounds b = Bounds();
  std::vector<std::string> out;
  for (size_t i = 0; i < genes.size() && i < tuned_.size(); ++i) {
    const double tol = 0.005 * (b.upper[i] - b.lower[i]);
    if (genes[i] <= b.lower[i] + tol) out.push_back(tuned_[i].name + " lower");
    if (genes[i] >= b.upper[i] - tol) out.push_back(tuned_[i].name + " upper");
  }
  return out;
}

namespace {

// The fitness of one individual from its cost run and its margin check.
FitnessValue Assemble(const CostTerms& cost, const TdmCheck& margin, const CaseConfig& c) {
  const double required = c.tdm.required;
  FitnessValue f;
  f.J = cost.J;
  f.violation = margin.satisfied ? 0.0 : std::max(0.0, required - margin.margin_s);
  // A loop that fails only at exactly `required` (margin_s == required) still violates.
  if (!margin.satisfied && f.violation == 0.0) f.violation = c.tdm.resolution;
  f.extras = {cost.linf,
              cost.rms,
              cost.control,
              margin.margin_s,
              cost.diverged ? 1.0 : 0.0,
              static_cast<double>(margin.tried.size())};
  return f;
}

}  // namespace

FitnessValue TuningProblem::Fitness(const Genes& genes) const {
  CaseConfig c = Apply(genes);
  c.tdm.scan_step = screen_scan_step_;
  // The cost run and the margin check are independent: two tasks, so that an idle thread at
  // the end of a generation can take one (the check's own runs are tasks too).
  CostTerms cost;
  TdmCheck margin;
  oneapi::tbb::parallel_invoke([&] { margin = CheckDelayMargin(c, kind_, c.tdm.required); },
                               [&] { cost = TuningCost(c, kind_, desired_); });
  return Assemble(cost, margin, c);
}

std::vector<CostTerms> TuningProblem::Costs(const std::vector<CaseConfig>& cases) const {
  std::vector<ClosedLoop> loops;
  loops.reserve(cases.size());
  std::vector<const ClosedLoop*> lanes;
  for (const CaseConfig& c : cases) {
    if (c.sim.dt != base_.sim.dt || c.sim.divergence_nz != base_.sim.divergence_nz)
      throw std::invalid_argument(
          "TuningProblem::Costs: a case with another sim.dt or "
          "sim.divergence_nz than the problem's");
    loops.emplace_back(c, kind_);
    lanes.push_back(&loops.back());
  }
  std::vector<CostTerms> costs(cases.size());
  SimulateInTasks(lanes, std::vector<const std::vector<double>*>(lanes.size(), &desired_.r),
                  OptionsFor(base_, Record::kCost), [&](size_t i, SimulationResult&& run) {
                    costs[i] = TrackingCost(run, desired_, cases[i].cost);
                  });
  return costs;
}

std::vector<FitnessValue> TuningProblem::BatchFitness(const std::vector<Genes>& points) const {
  std::vector<FitnessValue> out(points.size());
  ForEachGroup(points.size(), BatchGroupSize(), [&](size_t begin, size_t end) {
    std::vector<CaseConfig> cases;
    cases.reserve(end - begin);
    for (size_t i = begin; i < end; ++i) {
      cases.push_back(Apply(points[i]));
      cases.back().tdm.scan_step = screen_scan_step_;
    }
    // The group's cost runs, as lanes of the tied kernels; its margin checks, round by round
    // as lanes across the individuals (CheckDelayMargins). Both are oneTBB tasks.
    std::vector<CostTerms> costs;
    std::vector<TdmCheck> margins;
    oneapi::tbb::parallel_invoke(
        [&] { margins = CheckDelayMargins(cases, kind_, base_.tdm.required); },
        [&] { costs = Costs(cases); });
    for (size_t i = begin; i < end; ++i)
      out[i] = Assemble(costs[i - begin], margins[i - begin], cases[i - begin]);
  });
  return out;
}

}  // namespace adaptune::tuner
