#include "adaptune/tuner/worst_case.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

namespace adaptune::tuner {
namespace {

int ReadCount(JsonReader& r, const std::string& key, double lo, double hi) {
  const double v = r.Number(key);
  Require(v >= lo && v <= hi && v == std::floor(v), r.PathOf(key), v,
          r.PathOf(key) + " an integer in [" + FormatNumber(lo) + ", " + FormatNumber(hi) + "]");
  return static_cast<int>(v);
}

}  // namespace

WorstCaseOptions ReadWorstCaseOptions(const MonteCarloParams& mc) {
  RequireThat(!mc.worst_case.empty(), "montecarlo.worst_case",
              "missing: the worst-case search reads its settings here (configs/README.md)");
  JsonReader r(mc.worst_case, "montecarlo.worst_case");
  if (r.Has("$comment")) r.Raw("$comment");
  WorstCaseOptions o;
  o.algorithm = r.Choice("algorithm", {"ga", "isres"});
  o.ga.population = ReadCount(r, "population", 4, 1e5);
  o.ga.max_generations = ReadCount(r, "max_generations", 0, 1e6);
  o.ga.max_stall_generations = ReadCount(r, "max_stall_generations", 0, 1e6);
  {
    const double s = r.Number("seed");
    Require(s >= 0 && s <= 9007199254740992.0 && s == std::floor(s), r.PathOf("seed"), s,
            r.PathOf("seed") + " an integer in [0, 2^53]");
    o.ga.seed = static_cast<std::uint64_t>(s);
  }
  o.polish_evaluations = ReadCount(r, "polish_evaluations", 0, 1e7);
  o.cobyla_initial_step = r.Positive("cobyla_initial_step");
  Require(o.cobyla_initial_step <= 1.0, r.PathOf("cobyla_initial_step"), o.cobyla_initial_step,
          r.PathOf("cobyla_initial_step") + " <= 1 (a fraction of each parameter's box)");
  o.cobyla_xtol = r.Positive("cobyla_xtol");
  o.grid_points = ReadCount(r, "grid_points", 2, 1000);
  if (r.Has("max_grid_cells")) o.max_grid_cells = ReadCount(r, "max_grid_cells", 1, 1e8);
  r.Finish();
  o.ga.Validate("montecarlo.worst_case");
  return o;
}

Json ToJson(const WorstCaseOptions& o) {
  return Json{{"algorithm", o.algorithm},
              {"ga", ToJson(o.ga)},
              {"polish_evaluations", o.polish_evaluations},
              {"cobyla_initial_step", o.cobyla_initial_step},
              {"cobyla_xtol", o.cobyla_xtol},
              {"grid_points", o.grid_points},
              {"max_grid_cells", o.max_grid_cells}};
}

WorstCaseProblem::WorstCaseProblem(const CaseConfig& cfg, const MapParams& map,
                                   const MonteCarloParams& mc, ControllerKind controller,
                                   Objective objective)
    : cfg_(cfg), map_(map), mc_(mc), controller_(controller), objective_(objective) {
  if (objective == Objective::kJ && !mc.tuning_command)
    throw std::logic_error("WorstCaseProblem: objective J needs montecarlo.tuning_command");
}

std::vector<double> WorstCaseProblem::Values(const Genes& genes) const {
  std::vector<double> v(genes.size());
  for (size_t i = 0; i < genes.size(); ++i)
    v[i] = mc_.parameters.at(i).FromUnit(genes[i], mc_.box_sigmas);
  return v;
}

FitnessValue WorstCaseProblem::Fitness(const Genes& genes) const {
  return FitnessOf(EvaluatePoint(cfg_, map_, mc_, {controller_}, Values(genes)));
}

std::vector<FitnessValue> WorstCaseProblem::BatchFitness(const std::vector<Genes>& points) const {
  std::vector<FitnessValue> out(points.size());
  ForEachGroup(points.size(), static_cast<size_t>(BestBatchWidth()), [&](size_t begin, size_t end) {
    std::vector<std::vector<double>> values;
    for (size_t i = begin; i < end; ++i) values.push_back(Values(points[i]));
    const std::vector<DispersedResult> r = EvaluatePointBatch(
        cfg_, map_, mc_, {controller_}, values, std::vector<std::uint64_t>(values.size(), 0));
    for (size_t i = begin; i < end; ++i) out[i] = FitnessOf(r[i - begin]);
  });
  return out;
}

FitnessValue WorstCaseProblem::FitnessOf(const DispersedResult& r) const {
  FitnessValue f;
  if (!r.ok()) {
    f.error = r.point.error;
    return f;
  }
  const DispersedOutcome& o = r.outcomes.front();
  const double obj = ObjectiveValue(objective_, o, map_);
  f.J = -obj;
  f.violation = 0.0;
  const StepMetrics& m = o.step.metrics;
  f.extras = {obj,
              m.overshoot,
              m.rise80_s,
              m.settle5_s,
              m.settle1_s,
              static_cast<double>(o.step.level),
              o.J ? *o.J : std::numeric_limits<double>::quiet_NaN()};
  return f;
}

tuner::Bounds WorstCaseProblem::Bounds() const {
  return {Genes(mc_.parameters.size(), 0.0), Genes(mc_.parameters.size(), 1.0)};
}

std::string WorstCaseProblem::Name() const {
  return std::string("worst case of ") + adaptune::Name(controller_) + ", maximise " +
         adaptune::Name(objective_);
}

std::vector<std::string> WorstCaseProblem::GeneNames() const {
  std::vector<std::string> n;
  for (const auto& p : mc_.parameters) n.push_back(p.path + " (unit)");
  return n;
}

std::vector<std::string> WorstCaseProblem::ExtraNames() const {
  return {"objective", "overshoot", "rise80_s", "settle5_s", "settle1_s", "level", "J"};
}

std::vector<std::vector<double>> BoxGrid(const MonteCarloParams& mc, int points, long max_cells,
                                         const std::string& field) {
  std::vector<std::vector<double>> axes;
  double cells = 1.0;
  for (const auto& p : mc.parameters) {
    const int n = p.distribution == Distribution::kBernoulli ? 2 : points;
    std::vector<double> v(n);
    for (int i = 0; i < n; ++i)
      v[i] = p.FromUnit(n == 1 ? 0.5 : static_cast<double>(i) / (n - 1), mc.box_sigmas);
    axes.push_back(v);
    cells *= n;
  }
  char count[64];
  std::snprintf(count, sizeof count, "%.0f", cells);
  RequireThat(cells <= static_cast<double>(max_cells), field,
              std::string(count) + " grid cells exceed montecarlo.worst_case.max_grid_cells = " +
                  std::to_string(max_cells) + " (fewer points, or raise the cap)");
  std::vector<std::vector<double>> grid;
  const size_t total = static_cast<size_t>(cells);
  grid.reserve(total);
  for (size_t k = 0; k < total; ++k) {
    std::vector<double> pt(axes.size());
    size_t rest = k;
    for (size_t i = axes.size(); i-- > 0;) {
      pt[i] = axes[i][rest % axes[i].size()];
      rest /= axes[i].size();
    }
    grid.push_back(pt);
  }
  return grid;
}

WorstCaseResult SearchWorstCase(const CaseConfig& cfg, const MapParams& map,
                                const MonteCarloParams& mc, ControllerKind controller,
                                Objective objective, const WorstCaseOptions& options, int threads,
                                const WorstCaseProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const WorstCaseProblem problem(cfg, map, mc, controller, objective);
  const Genes centre(mc.parameters.size(), 0.5);
  WorstCaseResult out;
  Individual best;
  GenerationLog last;
  auto log = [&](const GenerationLog& g) {
    out.log.push_back(g);
    if (progress) progress(g);
  };
  if (options.algorithm == "isres") {
    const long budget = static_cast<long>(options.ga.population) * (options.ga.max_generations + 1);
    const NloptOutcome r =
        RunIsres(problem, centre, options.ga.population, budget, 0.0, options.ga.seed, log);
    best = r.best;
    out.evaluations = r.evaluations;
    out.stop_reason = "isres: " + r.stop_reason;
  } else {
    const Ga ga(options.ga);
    const BatchEvaluator eval(threads);
    GaState s = ga.Initialize(problem, eval, {centre});
    log(s.log.back());
    s = ga.Evolve(problem, std::move(s), eval, [&](const GaState& st) { log(st.log.back()); });
    best = s.population[RankOrder(s.population).front()];
    out.evaluations = s.evaluations;
    out.stop_reason = "ga: " + s.stop_reason;
  }
  if (!out.log.empty()) last = out.log.back();
  if (options.polish_evaluations > 0 && best.f.error.empty()) {
    const NloptOutcome r =
        PolishCobyla(problem, best, options.polish_evaluations, options.cobyla_initial_step,
                     options.cobyla_xtol, 0.0, options.ga.population, last, log);
    best = r.best;
    out.evaluations += r.evaluations;
    out.stop_reason += "; cobyla: " + r.stop_reason;
  }
  // Worst cases of a box often sit on its faces, where COBYLA stops within its tolerance short
  // of the bound: every coordinate within 1e-3 of 0 or 1 is moved onto it, kept if worse.
  if (best.f.error.empty()) {
    Individual snapped = best;
    bool moved = false;
    for (double& s : snapped.x) {
      const double t = s < 1e-3 ? 0.0 : s > 1.0 - 1e-3 ? 1.0 : s;
      moved = moved || t != s;
      s = t;
    }
    if (moved) {
      snapped.f = SafeFitness(problem, snapped.x);
      ++out.evaluations;
      if (DebBetter(snapped.f, best.f)) best = snapped;
      out.stop_reason += std::string("; onto the box's faces: ") +
                         (best.x == snapped.x ? "worse, kept" : "not worse, discarded");
    }
  }
  RequireThat(best.f.error.empty(), "montecarlo.parameters",
              "no point of the box could be evaluated: " + best.f.error);
  out.worst = EvaluatePoint(cfg, map, mc, {controller}, problem.Values(best.x));
  out.objective = ObjectiveValue(objective, out.worst.outcomes.front(), map);
  if (out.objective != -best.f.J)
    throw std::logic_error(
        "SearchWorstCase: the re-evaluated worst point differs from the search's");
  out.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace adaptune::tuner
