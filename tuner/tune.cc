#include "adaptune/tuner/tune.h"

#include <algorithm>
#include <cmath>
#include <nlopt.hpp>
#include <sstream>

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/nlopt_algorithms.h"

namespace adaptune::tuner {

Algorithm ParseAlgorithm(const std::string& name, const std::string& field) {
  if (name == "ga") return Algorithm::kGa;
  if (name == "isres") return Algorithm::kIsres;
  if (name == "ga+cobyla") return Algorithm::kGaCobyla;
  throw ConfigError(field,
                    field + " = \"" + name + "\" violates " + field + " in {ga, isres, ga+cobyla}");
}

const char* Name(Algorithm a) {
  switch (a) {
    case Algorithm::kGa:
      return "ga";
    case Algorithm::kIsres:
      return "isres";
    case Algorithm::kGaCobyla:
      return "ga+cobyla";
  }
  return "?";
}

TunerOptions ReadTunerOptions(const Json& tuner) {
  JsonReader r(tuner, "tuner");
  if (r.Has("$comment")) r.Raw("$comment");
  TunerOptions o;
  o.algorithm = ParseAlgorithm(r.String("algorithm"), r.PathOf("algorithm"));
  o.ga = ReadGaOptions(r);
  o.initial_from_config = r.Bool("initial_from_config");
  {
    const double v = r.Number("polish_evaluations");
    RequireThat(std::floor(v) == v && v >= 0 && v <= 2e9, r.PathOf("polish_evaluations"),
                "expected an integer >= 0, got " + FormatNumber(v));
    o.polish_evaluations = static_cast<long>(v);
  }
  o.cobyla_initial_step = r.Number("cobyla_initial_step");
  Require(o.cobyla_initial_step > 0 && o.cobyla_initial_step <= 1, r.PathOf("cobyla_initial_step"),
          o.cobyla_initial_step, "0 < " + r.PathOf("cobyla_initial_step") + " <= 1");
  o.cobyla_xtol = r.Positive("cobyla_xtol");
  o.screen_scan_step = r.Positive("screen_scan_step");
  o.verification_grid = r.Positive("verification_grid");
  {
    JsonReader g = r.Object("genes");
    o.genes_by_id.resize(Controllers().size());
    for (ControllerKind k : TunableControllers()) {
      const std::string name = adaptune::Name(k);
      o.genes_by_id[k.id()] =
          g.Has(name) ? ReadGenes(g.Raw(name), k, g.PathOf(name)) : DefaultGenes(k);
    }
    g.Finish();
  }
  r.Finish();
  if (o.algorithm == Algorithm::kGaCobyla && o.ga.max_evaluations > 0) {
    // The GA needs at least its initial population from what the polish leaves.
    if (o.polish_evaluations + o.ga.population > o.ga.max_evaluations)
      throw ConfigError("tuner.polish_evaluations",
                        "tuner.polish_evaluations = " + std::to_string(o.polish_evaluations) +
                            " violates tuner.polish_evaluations + tuner.population <= "
                            "tuner.max_evaluations (= " +
                            std::to_string(o.ga.max_evaluations) + ")");
  }
  return o;
}

namespace {

GaOptions GaShare(const TunerOptions& o) {
  GaOptions g = o.ga;
  if (o.algorithm == Algorithm::kGaCobyla && g.max_evaluations > 0)
    g.max_evaluations -= o.polish_evaluations;
  return g;
}

// The GA's largest possible number of evaluations: ISRES's budget when none is set, so that
// the comparison is at equal budget.
long GaMaxEvaluations(const GaOptions& g) {
  if (g.max_evaluations > 0) return g.max_evaluations;
  return g.population + static_cast<long>(g.max_generations) * g.children_per_generation();
}

}  // namespace

void CheckTunerOptions(const CaseConfig& cfg, const TunerOptions& o) {
  Require(o.screen_scan_step >= cfg.tdm.resolution && o.screen_scan_step <= cfg.tdm.max_delay,
          "tuner.screen_scan_step", o.screen_scan_step,
          "tdm.resolution (= " + FormatNumber(cfg.tdm.resolution) +
              ") <= tuner.screen_scan_step <= tdm.max_delay (= " + FormatNumber(cfg.tdm.max_delay) +
              ")");
  Require(o.verification_grid <= o.screen_scan_step, "tuner.verification_grid", o.verification_grid,
          "tuner.verification_grid <= tuner.screen_scan_step (= " +
              FormatNumber(o.screen_scan_step) + ")");
  Require(cfg.tdm.required / o.verification_grid <= 1e6, "tuner.verification_grid",
          o.verification_grid,
          "tdm.required / tuner.verification_grid <= 1e6 (delayed runs of the verification)");
}

Tuning::Tuning(const CaseConfig& cfg, ControllerKind kind, int threads, RemoteBatch remote)
    : cfg_(cfg),
      kind_(kind),
      options_(ReadTunerOptions(cfg.tuner)),
      problem_(cfg, kind, options_.genes(kind), options_.screen_scan_step),
      ga_(GaShare(options_)),
      eval_(threads, std::move(remote)) {
  CheckTunerOptions(cfg, options_);
  // The summary's HQ delay margin runs the map's step: its section is checked now, not after
  // the search.
  ReadMapParams(cfg);
  if (options_.initial_from_config) {
    const Bounds b = problem_.Bounds();
    const Genes g = problem_.ConfigGenes();
    const auto& tuned = problem_.tuned();
    for (size_t i = 0; i < g.size(); ++i) {
      const double v = GetGain(cfg_, tuned[i].path);
      RequireThat(g[i] >= b.lower[i] && g[i] <= b.upper[i],
                  std::string("tuner.genes.") + adaptune::Name(kind),
                  "gene " + tuned[i].name + ": " + tuned[i].path + " = " + FormatNumber(v) +
                      " lies outside [" + FormatNumber(tuned[i].lower) + ", " +
                      FormatNumber(tuned[i].upper) +
                      "]; widen the bounds or set tuner.initial_from_config = false");
    }
  }
}

int Tuning::PlannedGenerations() const {
  const GaOptions& g = ga_.options();
  const int P = g.population;
  if (options_.algorithm == Algorithm::kIsres)
    return static_cast<int>((GaMaxEvaluations(options_.ga) + P - 1) / P);
  int gens = g.max_generations;
  if (g.max_evaluations > 0)
    gens = std::min<long>(gens, (g.max_evaluations - P) / g.children_per_generation());
  if (options_.algorithm == Algorithm::kGaCobyla)
    gens += static_cast<int>((options_.polish_evaluations + P - 1) / P);
  return gens;
}

long Tuning::PlannedEvaluations() const {
  const GaOptions& g = ga_.options();
  if (options_.algorithm == Algorithm::kIsres) return GaMaxEvaluations(options_.ga);
  long n = GaMaxEvaluations(g);
  if (options_.algorithm == Algorithm::kGaCobyla) n += options_.polish_evaluations;
  return n;
}

TuneOutcome Tuning::Run(std::optional<GaState> resume, const Progress& user_progress) const {
  TuneOutcome out;
  const int P = options_.ga.population;
  // A StopTuning from the caller's callback: remembered, the callback silenced, and the
  // algorithm ended at the point it was called for (NLopt through its own forced stop).
  bool stopped = false;
  const Progress progress = [&](const std::vector<GenerationLog>& log, const GaState* state) {
    if (stopped || !user_progress) return;
    try {
      user_progress(log, state);
    } catch (const StopTuning&) {
      stopped = true;
      throw;
    }
  };
  auto nlopt_stop = [&](const std::vector<GenerationLog>& log) {
    try {
      progress(log, nullptr);
    } catch (const StopTuning&) {
      throw nlopt::forced_stop();
    }
  };
  if (options_.algorithm == Algorithm::kIsres) {
    const Genes start = options_.initial_from_config ? problem_.ConfigGenes() : [&] {
      const Bounds b = problem_.Bounds();
      Genes m(b.size());
      for (int i = 0; i < b.size(); ++i) m[i] = 0.5 * (b.lower[i] + b.upper[i]);
      return m;
    }();
    std::vector<GenerationLog> log;
    const NloptOutcome r =
        RunIsres(problem_, start, P, GaMaxEvaluations(options_.ga), options_.ga.max_time_s,
                 options_.ga.seed, [&](const GenerationLog& g) {
                   log.push_back(g);
                   nlopt_stop(log);
                 });
    out.best = r.best;
    out.evaluations = r.evaluations;
    out.generations = static_cast<int>(r.log.size());
    out.stop_reason = stopped ? kStoppedByCaller : r.stop_reason;
    out.log = r.log;
    return out;
  }

  GaState s;
  if (resume) {
    s = std::move(*resume);
  } else {
    std::vector<Genes> seeds;
    if (options_.initial_from_config) seeds.push_back(problem_.ConfigGenes());
    s = ga_.Initialize(problem_, eval_, seeds);
    try {
      progress(s.log, &s);
    } catch (const StopTuning&) {
    }
  }
  if (!stopped) {
    // Evolve hands its state to the callback by reference and loses it when the callback
    // throws: the state of the generation the caller stopped at is kept here.
    std::optional<GaState> at_stop;
    try {
      s = ga_.Evolve(problem_, std::move(s), eval_, [&](const GaState& st) {
        try {
          progress(st.log, &st);
        } catch (const StopTuning&) {
          at_stop = st;
          throw;
        }
      });
    } catch (const StopTuning&) {
      s = std::move(*at_stop);
    }
  }
  if (stopped) s.stop_reason = kStoppedByCaller;
  const std::vector<int> order = RankOrder(s.population);
  out.best = s.population[order[0]];
  out.evaluations = s.evaluations;
  out.generations = s.generation;
  out.stop_reason = s.stop_reason;
  out.log = s.log;
  if (options_.algorithm == Algorithm::kGaCobyla && !stopped) {
    std::vector<GenerationLog> log = s.log;
    // With a budget, COBYLA gets whatever the GA left of it (at least polish_evaluations).
    const long polish = options_.ga.max_evaluations > 0
                            ? options_.ga.max_evaluations - s.evaluations
                            : options_.polish_evaluations;
    const NloptOutcome r =
        PolishCobyla(problem_, out.best, polish, options_.cobyla_initial_step, options_.cobyla_xtol,
                     options_.ga.max_time_s, P, s.log.back(), [&](const GenerationLog& g) {
                       log.push_back(g);
                       nlopt_stop(log);
                     });
    out.best = r.best;
    out.evaluations += r.evaluations;
    out.stop_reason =
        "ga: " + s.stop_reason + "; cobyla: " + (stopped ? kStoppedByCaller : r.stop_reason);
    out.log.insert(out.log.end(), r.log.begin(), r.log.end());
  }
  out.ga = std::move(s);
  return out;
}

TuneSummary Tuning::Summarise(const TuneOutcome& out) const {
  TuneSummary s;
  // Candidates in rank order: the search's best first, then (GA) the rest of the final
  // population; only those the screen found feasible can be reported as feasible.
  std::vector<Individual> candidates{out.best};
  if (out.ga)
    for (int i : RankOrder(out.ga->population))
      if (!(out.ga->population[i] == out.best)) candidates.push_back(out.ga->population[i]);
  Verification& v = s.verification;
  v.grid_s = options_.verification_grid;
  const double required = cfg_.tdm.required;
  s.best = out.best;
  std::vector<Genes> tried;
  for (size_t rank = 0; rank < candidates.size(); ++rank) {
    const Individual& c = candidates[rank];
    if (!c.f.feasible()) break;  // ranked: the rest are infeasible too
    // A converged population holds copies: each point is checked once.
    if (std::find(tried.begin(), tried.end(), c.x) != tried.end()) continue;
    tried.push_back(c.x);
    const GridCheck g = CheckDelayGrid(problem_.Apply(c.x), kind_, required, v.grid_s);
    ++v.candidates_tried;
    v.runs += g.runs;
    if (g.passed) {
      v.passed = true;
      s.best = c;
      break;
    }
    ++v.screening_failures;
    v.failed.push_back(Json{{"rank", rank},
                            {"J", ExactNumber(c.f.J)},
                            {"first_unstable_s", *g.first_unstable_s},
                            {"runs", g.runs}});
  }
  CaseConfig best = cfg_;  // with its map section: the HQ margin runs the map's step
  problem_.ApplyTo(&best, s.best.x);
  s.margin = TimeDelayMargin(best, kind_);
  s.hq = HqDelayMargins(best, kind_);
  s.at_bound = problem_.AtBound(s.best.x);
  s.config_gains.x = problem_.ConfigGenes();
  s.config_gains.f = SafeFitness(problem_, s.config_gains.x);
  return s;
}

Json Tuning::Parameters(const Genes& x) const {
  Json p = Json::object();
  const std::vector<double> v = problem_.Decode(x);
  for (size_t i = 0; i < v.size(); ++i) p[problem_.tuned()[i].name] = v[i];
  return p;
}

namespace {

Json Scored(const Tuning& t, const Individual& ind) {
  const FitnessValue& f = ind.f;
  auto extra = [&](int i) { return ExactNumber(f.extras.empty() ? NAN : f.extras[i]); };
  Json genes = Json::array();
  for (double g : ind.x) genes.push_back(g);
  Json j{{"parameters", t.Parameters(ind.x)},
         {"genes", genes},
         {"J", ExactNumber(f.J)},
         {"terms",
          {{"linf", extra(TuningProblem::kLinf)},
           {"rms", extra(TuningProblem::kRms)},
           {"control", extra(TuningProblem::kControl)}}},
         {"violation", ExactNumber(f.violation)},
         {"feasible", f.feasible()},
         {"constraint_margin_s", extra(TuningProblem::kMargin)},
         {"diverged", !f.extras.empty() && f.extras[TuningProblem::kDiverged] != 0.0}};
  if (!f.error.empty()) j["error"] = f.error;
  return j;
}

}  // namespace

Json Tuning::Result(const TuneOutcome& out, const TuneSummary& summary) const {
  Json best = Scored(*this, summary.best);
  best["time_delay_margin_s"] = summary.margin.MarginJson();
  best["margin_search"] = {{"simulations", summary.margin.simulations()},
                           {"at_least", summary.margin.at_least}};
  best["hq_delay_margin_s"] = summary.hq.MarginJson();
  best["hq_delay_margin_search"] = {{"simulations", summary.hq.simulations()},
                                    {"grid_s", summary.hq.grid_s}};
  best["at_bound"] = summary.at_bound;
  const Verification& v = summary.verification;
  const Json verification{{"grid_s", v.grid_s},
                          {"required_s", cfg_.tdm.required},
                          {"runs", v.runs},
                          {"passed", v.passed},
                          {"candidates_tried", v.candidates_tried},
                          {"screening_failures", v.screening_failures},
                          {"failed_candidates", v.failed},
                          {"screen_scan_step_s", problem_.screen_scan_step()}};
  Json genes = Json::array();
  for (const auto& g : problem_.tuned()) genes.push_back(ToJson(g));
  Json options = ToJson(ga_.options());
  options["algorithm"] = Name(options_.algorithm);
  options["initial_from_config"] = options_.initial_from_config;
  options["screen_scan_step"] = options_.screen_scan_step;
  options["verification_grid"] = options_.verification_grid;
  if (options_.algorithm == Algorithm::kGaCobyla) {
    options["polish_evaluations"] = options_.polish_evaluations;
    options["cobyla_initial_step"] = options_.cobyla_initial_step;
    options["cobyla_xtol"] = options_.cobyla_xtol;
  }
  if (options_.algorithm == Algorithm::kIsres)
    options["isres_max_evaluations"] = GaMaxEvaluations(options_.ga);
  return Json{{"controller", adaptune::Name(kind_)},
              {"algorithm", Name(options_.algorithm)},
              {"problem", problem_.Name()},
              {"seed", options_.ga.seed},
              {"best", best},
              {"search_best", Scored(*this, out.best)},
              {"verification", verification},
              {"config_gains", Scored(*this, summary.config_gains)},
              {"evaluations", out.evaluations},
              {"generations", out.generations},
              {"stop_reason", out.stop_reason},
              {"required_margin_s", cfg_.tdm.required},
              {"options", options},
              {"genes", genes}};
}

std::string Tuning::HistoryCsv(const std::vector<GenerationLog>& log) const {
  // Every number as the shortest text that reads back as the same double (0.3, not
  // 0.29999999999999999): the same values as before, exactly.
  std::ostringstream os;
  os << "generation,evaluations,best_J,best_violation,best_feasible,feasible_fraction,stall";
  for (const auto& e : problem_.ExtraNames()) os << ",best_" << e;
  for (const auto& g : problem_.tuned()) os << "," << g.name;
  os << "\n";
  for (const auto& g : log) {
    os << g.generation << ',' << g.evaluations << ',' << FormatNumber(g.best.f.J) << ','
       << FormatNumber(g.best.f.violation) << ',' << (g.best.f.feasible() ? 1 : 0) << ','
       << FormatNumber(g.feasible_fraction) << ',' << g.stall;
    for (double e : g.best.f.extras) os << ',' << FormatNumber(e);
    for (size_t i = g.best.f.extras.size(); i < problem_.ExtraNames().size(); ++i) os << ",nan";
    for (double v : problem_.Decode(g.best.x)) os << ',' << FormatNumber(v);
    os << "\n";
  }
  return os.str();
}

Json Tuning::TunedConfig(const Individual& best) const {
  return problem_.TunedConfig(cfg_.resolved, best.x);
}

Json Tuning::Checkpoint(const GaState& state) const {
  Json cp{{"format", kCheckpointFormat},
          {"controller", adaptune::Name(kind_)},
          {"algorithm", Name(options_.algorithm)},
          {"config", cfg_.resolved},
          {"state", StateToJson(state)}};
  StampWriter(&cp);
  return cp;
}

}  // namespace adaptune::tuner
