#include "adaptune/tuner/pareto.h"

#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/tune.h"

namespace adaptune::tuner {

const char* Name(ObjectiveKind k) {
  switch (k) {
    case ObjectiveKind::kJ:
      return "J";
    case ObjectiveKind::kTimeDelayMargin:
      return "time_delay_margin";
    case ObjectiveKind::kHqDelayMargin:
      return "hq_delay_margin";
  }
  return "?";
}

const char* Column(ObjectiveKind k) {
  switch (k) {
    case ObjectiveKind::kJ:
      return "J";
    case ObjectiveKind::kTimeDelayMargin:
      return "time_delay_margin_s";
    case ObjectiveKind::kHqDelayMargin:
      return "hq_delay_margin_s";
  }
  return "?";
}

bool ParetoOptions::has(ObjectiveKind k) const {
  return std::find(objectives.begin(), objectives.end(), k) != objectives.end();
}

namespace {

// value = k step with k whole (within 1e-9 k), else a ConfigError naming `field`:
// "<field> = k <step_name> (= step) with k whole".
void RequireWholeMultiple(double value, double step, const std::string& field,
                          const std::string& step_name) {
  const double k = value / step;
  Require(std::abs(k - std::round(k)) <= 1e-9 * k, field, value,
          field + " = k " + step_name + " (= " + FormatNumber(step) + ") with k whole");
}

int ReadInt(JsonReader& r, const std::string& key, double lo, double hi) {
  const double v = r.Number(key);
  RequireThat(std::floor(v) == v, r.PathOf(key), "expected an integer, got " + FormatNumber(v));
  Require(v >= lo && v <= hi, r.PathOf(key), v,
          FormatNumber(lo) + " <= " + r.PathOf(key) + " <= " + FormatNumber(hi));
  return static_cast<int>(v);
}

}  // namespace

ParetoOptions ReadParetoOptions(const CaseConfig& cfg) {
  RequireThat(cfg.resolved.is_null() || cfg.resolved.contains("pareto"), "pareto",
              "the config has no pareto section (configs/paper.json has one to copy)");
  JsonReader r(cfg.pareto, "pareto");
  if (r.Has("$comment")) r.Raw("$comment");
  ParetoOptions o;
  {
    const Json& a = r.Raw("objectives");
    const std::string path = r.PathOf("objectives");
    RequireThat(a.is_array(), path, "expected an array of objective names");
    for (size_t i = 0; i < a.size(); ++i) {
      const std::string p = path + "[" + std::to_string(i) + "]";
      RequireThat(a[i].is_string(), p, "expected a string");
      const std::string n = a[i].get<std::string>();
      ObjectiveKind k;
      if (n == "J")
        k = ObjectiveKind::kJ;
      else if (n == "time_delay_margin")
        k = ObjectiveKind::kTimeDelayMargin;
      else if (n == "hq_delay_margin")
        k = ObjectiveKind::kHqDelayMargin;
      else
        throw ConfigError(p, p + " = \"" + n + "\" violates " + p +
                                 " in {J, time_delay_margin, hq_delay_margin}");
      RequireThat(!o.has(k), p, "\"" + n + "\" is listed twice");
      o.objectives.push_back(k);
    }
    // J and the stability margin are the trade-off; the HQ margin is an optional third.
    RequireThat(a.size() >= 2 && o.objectives[0] == ObjectiveKind::kJ &&
                    o.objectives[1] == ObjectiveKind::kTimeDelayMargin,
                path,
                "expected [\"J\", \"time_delay_margin\"] or [\"J\", \"time_delay_margin\", "
                "\"hq_delay_margin\"]");
  }
  o.max_margin_s = r.Number("max_margin_s");
  Require(o.max_margin_s >= cfg.tdm.scan_step && o.max_margin_s <= cfg.tdm.max_delay,
          r.PathOf("max_margin_s"), o.max_margin_s,
          "tdm.scan_step (= " + FormatNumber(cfg.tdm.scan_step) +
              ") <= " + r.PathOf("max_margin_s") +
              " <= tdm.max_delay (= " + FormatNumber(cfg.tdm.max_delay) + ")");
  // The scan visits multiples of tdm.scan_step: a loop stable over the whole scan gets the last
  // one as its margin, so a cap between two of them would never be reached, and a margin
  // reference above the last could be dominated by no point.
  RequireWholeMultiple(o.max_margin_s, cfg.tdm.scan_step, r.PathOf("max_margin_s"),
                       "tdm.scan_step");
  o.screen_scan_step = r.Number("screen_scan_step");
  {
    // The screen's scan must reach the cap as the full one does, and visit only delays the
    // full scan visits too (so that a screened instability is one the full search sees).
    const std::string p = r.PathOf("screen_scan_step");
    Require(o.screen_scan_step >= cfg.tdm.scan_step && o.screen_scan_step <= o.max_margin_s, p,
            o.screen_scan_step,
            "tdm.scan_step (= " + FormatNumber(cfg.tdm.scan_step) + ") <= " + p +
                " <= pareto.max_margin_s (= " + FormatNumber(o.max_margin_s) + ")");
    RequireWholeMultiple(o.screen_scan_step, cfg.tdm.scan_step, p, "tdm.scan_step");
    RequireWholeMultiple(o.max_margin_s, o.screen_scan_step, r.PathOf("max_margin_s"), p);
  }
  o.nsga.population = ReadInt(r, "population", 0, 1e6);
  o.nsga.max_generations = ReadInt(r, "max_generations", 0, 1e9);
  {
    const Json& raw = r.Raw("seed");
    const bool ok =
        (raw.is_number_unsigned() && raw.get<std::uint64_t>() <= (std::uint64_t{1} << 53)) ||
        (raw.is_number_integer() && raw.get<std::int64_t>() >= 0);
    RequireThat(ok, r.PathOf("seed"), "expected an integer in [0, 2^53], got " + raw.dump());
    o.nsga.seed = raw.get<std::uint64_t>();
  }
  o.nsga.crossover_probability = r.Number("crossover_probability");
  o.nsga.sbx_eta = r.Number("sbx_eta");
  o.nsga.mutation_eta = r.Number("mutation_eta");
  o.nsga.mutation_probability = r.Number("mutation_probability");
  o.nsga.Validate(r.path());
  o.initial_from_config = r.Bool("initial_from_config");
  {
    // Every key given (so that switching the HQ objective on needs no other edit); those of
    // the objectives in use must be dominated by attainable points, or the hypervolume is 0
    // for every front: J >= 0, margins <= max_margin_s.
    JsonReader ref = r.Object("reference_point");
    for (ObjectiveKind k :
         {ObjectiveKind::kJ, ObjectiveKind::kTimeDelayMargin, ObjectiveKind::kHqDelayMargin}) {
      const std::string key = Column(k);
      const double v = ref.Number(key);
      if (!o.has(k)) continue;
      if (k == ObjectiveKind::kJ)
        Require(v > 0 && std::isfinite(v), ref.PathOf(key), v,
                ref.PathOf(key) +
                    " > 0 and finite (J >= 0: a reference at or below 0 is dominated by no "
                    "point)");
      else
        Require(v >= -1.0 && v < o.max_margin_s, ref.PathOf(key), v,
                "-1 <= " + ref.PathOf(key) +
                    " < pareto.max_margin_s (= " + FormatNumber(o.max_margin_s) +
                    "; a margin reference at the cap is dominated by no point)");
    }
    ref.Finish();
    for (ObjectiveKind k : o.objectives)
      o.reference_point.push_back(cfg.pareto.at("reference_point").at(Column(k)).get<double>());
  }
  o.read_margins_s = r.Numbers("read_margins_s");
  for (size_t i = 0; i < o.read_margins_s.size(); ++i) {
    const std::string p = r.PathOf("read_margins_s") + "[" + std::to_string(i) + "]";
    Require(o.read_margins_s[i] >= 0 && o.read_margins_s[i] <= o.max_margin_s, p,
            o.read_margins_s[i], "0 <= " + p + " <= pareto.max_margin_s");
  }
  r.Finish();
  return o;
}

Json ToJson(const ParetoOptions& o) {
  Json obj = Json::array(), ref = Json::object();
  for (size_t i = 0; i < o.objectives.size(); ++i) {
    obj.push_back(Name(o.objectives[i]));
    ref[Column(o.objectives[i])] = o.reference_point[i];
  }
  return Json{{"objectives", obj},
              {"max_margin_s", o.max_margin_s},
              {"screen_scan_step", o.screen_scan_step},
              {"population", o.nsga.population},
              {"max_generations", o.nsga.max_generations},
              {"seed", o.nsga.seed},
              {"crossover_probability", o.nsga.crossover_probability},
              {"sbx_eta", o.nsga.sbx_eta},
              {"mutation_eta", o.nsga.mutation_eta},
              {"mutation_probability", o.nsga.mutation_probability},
              {"initial_from_config", o.initial_from_config},
              {"reference_point", ref},
              {"read_margins_s", o.read_margins_s}};
}

namespace {

// The case for the evaluations: the JSON members not needed by the runs emptied (the map
// section stays: the HQ margin runs the map's step), tdm.max_delay at the cap, tdm.scan_step
// the scan's.
CaseConfig Stripped(const CaseConfig& cfg, double cap, double scan_step, bool hq) {
  CaseConfig c = cfg;
  if (!hq) c.resolved = Json();  // the HQ margin's map checks read the plant section from it
  c.tuner = c.frf = c.report = c.pareto = Json::object();
  c.tdm.max_delay = cap;
  c.tdm.scan_step = scan_step;
  return c;
}

}  // namespace

ParetoProblem::ParetoProblem(const CaseConfig& cfg, ControllerKind kind,
                             std::vector<GeneSpec> genes, const ParetoOptions& options,
                             MarginScan scan)
    : tuning_(cfg, kind, std::move(genes)),
      objectives_(options.objectives),
      max_margin_s_(options.max_margin_s) {
  base_ = Stripped(cfg, max_margin_s_,
                   scan == MarginScan::kScreen ? options.screen_scan_step : cfg.tdm.scan_step,
                   options.has(ObjectiveKind::kHqDelayMargin));
}

std::string ParetoProblem::Name() const {
  std::string s = std::string("pareto front of ") + adaptune::Name(tuning_.kind()) + ": J";
  for (size_t i = 1; i < objectives_.size(); ++i) s += " vs " + std::string(Column(objectives_[i]));
  return s + " (margins capped at " + FormatNumber(max_margin_s_) + " s, scanned in " +
         FormatNumber(base_.tdm.scan_step) + " s)";
}

std::vector<std::string> ParetoProblem::ObjectiveNames() const {
  std::vector<std::string> n;
  for (ObjectiveKind k : objectives_)
    n.push_back(k == ObjectiveKind::kJ ? "J" : std::string("-") + Column(k));
  return n;
}

std::vector<std::string> ParetoProblem::ExtraNames() const {
  return {"linf", "rms", "control", "diverged", "margin_at_cap", "margin_runs", "hq_runs"};
}

double ParetoProblem::Natural(const std::vector<double>& f, size_t i) const {
  return objectives_[i] == ObjectiveKind::kJ ? f[i] : -f[i];
}

bool ParetoProblem::HasHq() const {
  return std::find(objectives_.begin(), objectives_.end(), ObjectiveKind::kHqDelayMargin) !=
         objectives_.end();
}

ParetoProblem::Value ParetoProblem::Assemble(const CostTerms& cost, const TdmResult& margin,
                                             const HqDelayMargin& hqm) const {
  Value v;
  v.objectives = {cost.J, -std::min(margin.margin_s, max_margin_s_)};
  if (HasHq()) v.objectives.push_back(-(hqm.margin_s[1] ? *hqm.margin_s[1] : -base_.tdm.hq_grid));
  v.extras = {cost.linf,
              cost.rms,
              cost.control,
              cost.diverged ? 1.0 : 0.0,
              margin.at_least ? 1.0 : 0.0,
              static_cast<double>(margin.simulations()),
              static_cast<double>(hqm.simulations())};
  return v;
}

ParetoProblem::Value ParetoProblem::Evaluate(const Genes& genes) const {
  CaseConfig c = base_;
  tuning_.ApplyTo(&c, genes);
  const ControllerKind kind = tuning_.kind();
  CostTerms cost;
  TdmResult margin;
  HqDelayMargin hqm;
  oneapi::tbb::parallel_invoke([&] { margin = TimeDelayMargin(c, kind); },
                               [&] { cost = TuningCost(c, kind, tuning_.desired()); },
                               [&] {
                                 if (HasHq()) hqm = HqDelayMargins(c, kind);
                               });
  return Assemble(cost, margin, hqm);
}

std::vector<ParetoProblem::Value> ParetoProblem::EvaluateBatch(
    const std::vector<Genes>& points) const {
  const ControllerKind kind = tuning_.kind();
  std::vector<Value> out(points.size());
  ForEachGroup(points.size(), BatchGroupSize(), [&](size_t begin, size_t end) {
    std::vector<CaseConfig> cases(end - begin, base_);
    for (size_t i = begin; i < end; ++i) tuning_.ApplyTo(&cases[i - begin], points[i]);
    std::vector<CostTerms> costs;
    std::vector<TdmResult> margins;
    std::vector<HqDelayMargin> hqm(cases.size());
    oneapi::tbb::parallel_invoke(
        [&] { margins = TimeDelayMargins(cases, kind); }, [&] { costs = tuning_.Costs(cases); },
        [&] {
          if (!HasHq()) return;
          oneapi::tbb::parallel_for(size_t{0}, cases.size(),
                                    [&](size_t i) { hqm[i] = HqDelayMargins(cases[i], kind); });
        });
    for (size_t i = begin; i < end; ++i)
      out[i] = Assemble(costs[i - begin], margins[i - begin], hqm[i - begin]);
  });
  return out;
}

std::optional<size_t> BestJAtMargin(const std::vector<double>& J, const std::vector<double>& margin,
                                    double margin_s) {
  std::optional<size_t> best;
  for (size_t i = 0; i < J.size(); ++i)
    if (margin[i] >= margin_s - 1e-9 && (!best || J[i] < J[*best])) best = i;
  return best;
}

Json ToJson(const ParetoCheckpoint& cp) {
  Json names = Json::array(), states = Json::array();
  for (size_t i = 0; i < cp.controllers.size(); ++i) {
    names.push_back(adaptune::Name(cp.controllers[i]));
    states.push_back(cp.states[i] ? ToJson(*cp.states[i]) : Json(nullptr));
  }
  Json j{{"format", kParetoCheckpointFormat},
         {"config", cp.config},
         {"controllers", names},
         {"states", states}};
  StampWriter(&j);
  return j;
}

ParetoCheckpoint ReadParetoCheckpoint(const std::string& text, const std::string& file,
                                      std::optional<int> max_generations) {
  auto fail = [&](const std::string& field, const std::string& why) {
    return ConfigError(field, file + ": " + field + " " + why);
  };
  Json j;
  try {
    j = ParseJsonStrict(text, "checkpoint", file);
  } catch (const ConfigError& e) {
    throw ConfigError("checkpoint", file + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw fail("checkpoint", "is not a JSON object");
  if (j.contains("format") && j["format"] == "adaptune-pareto-checkpoint-1")
    throw fail("checkpoint.format",
               "adaptune-pareto-checkpoint-1 was written by an older adaptune and does not say "
               "which version it was: it is not resumed (rerun the search)");
  const std::vector<std::string> keys = {"format",      "version", "git_commit", "config",
                                         "controllers", "states",  "timing",     "checksum"};
  for (const std::string& k : keys)
    if (!j.contains(k)) throw fail("checkpoint." + k, "missing");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end())
      throw fail("checkpoint." + it.key(), "unknown key");
  if (j["format"] != kParetoCheckpointFormat)
    throw fail("checkpoint.format", std::string("is not \"") + kParetoCheckpointFormat + "\"");
  if (!j["checksum"].is_string() || j["checksum"].get<std::string>() != CheckpointChecksum(j))
    throw fail("checkpoint.checksum", "does not match the contents (damaged or edited file)");
  ParetoCheckpoint cp;
  try {
    cp.writer = ReadWriter(j, "checkpoint.");
    if (max_generations) SetPath(&j["config"], "pareto.max_generations", *max_generations);
    cp.config = j["config"];
    const CaseConfig cfg = ParseConfig(cp.config);
    const ParetoOptions opt = ReadParetoOptions(cfg);
    const TunerOptions tuner = ReadTunerOptions(cfg.tuner);
    const Json& names = j["controllers"];
    const Json& states = j["states"];
    if (!names.is_array() || names.empty())
      throw fail("checkpoint.controllers", "expected a non-empty array");
    if (!states.is_array() || states.size() != names.size())
      throw fail("checkpoint.states", "expected one entry per controller");
    for (size_t i = 0; i < names.size(); ++i) {
      const std::string at = "checkpoint.controllers[" + std::to_string(i) + "]";
      if (!names[i].is_string()) throw fail(at, "expected a string");
      const ControllerKind k = ParseController(names[i].get<std::string>(), at);
      const auto list = TunableControllers();
      if (std::find(list.begin(), list.end(), k) == list.end()) throw fail(at, "is not tunable");
      if (std::find(cp.controllers.begin(), cp.controllers.end(), k) != cp.controllers.end())
        throw fail(at, "is listed twice");
      cp.controllers.push_back(k);
      const std::string sp = "checkpoint.states[" + std::to_string(i) + "]";
      if (states[i].is_null()) {
        cp.states.emplace_back();
        continue;
      }
      Nsga2State s = Nsga2StateFromJson(states[i], sp);
      const ParetoProblem problem(cfg, k, tuner.genes(k), opt);
      CheckState(s, problem, opt.nsga, sp);
      cp.states.push_back(std::move(s));
    }
    const Json& t = j["timing"];
    if (!t.is_object() || !t.contains("elapsed_s") || !t["elapsed_s"].is_number() ||
        !std::isfinite(t["elapsed_s"].get<double>()) || t["elapsed_s"].get<double>() < 0)
      throw fail("checkpoint.timing.elapsed_s", "expected a finite number >= 0");
    cp.elapsed_s = t["elapsed_s"].get<double>();
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    if (what.rfind(file + ": ", 0) == 0) throw;
    throw ConfigError(e.path(), file + ": " + what);
  } catch (const std::exception& e) {
    throw fail("checkpoint", std::string("is inconsistent: ") + e.what());
  }
  return cp;
}

}  // namespace adaptune::tuner
