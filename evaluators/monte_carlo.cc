#include "adaptune/evaluators/monte_carlo.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <optional>
#include <set>
#include <sstream>

#include "adaptune/evaluators/statistics.h"
#include "adaptune/src/closed_loop.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "adaptune/src/simulator.h"

namespace adaptune {
namespace {

const char* kPitchBreak = "plant.pitch_break";

// The extreme uniform draws SampleUniform can return: (0 + 1/2) 2^-52 and (2^52 - 1/2) 2^-52,
// both exact doubles (with 53 bits, (2^53 - 1/2) 2^-53 would round to 1).
constexpr double kUniformMin = 0x1.0p-53;
constexpr double kUniformMax = 1.0 - 0x1.0p-53;

Json ValueJson(const std::string& path, double v) {
  return path == kPitchBreak ? Json(v != 0.0) : Json(v);
}

std::string Override(const std::string& path, double v) {
  return path + "=" + (path == kPitchBreak ? (v != 0.0 ? "true" : "false") : FormatNumber(v));
}

// The config JSON of a point: for the step (plant.pitch_break = map.pitch_break unless it is
// dispersed), or for the tuning command (the case's own plant.pitch_break unless dispersed).
Json PointJson(const CaseConfig& cfg, const MapParams& map, const MonteCarloParams& mc,
               const std::vector<double>& values, bool step) {
  Json j = cfg.resolved;
  if (step) j["plant"]["pitch_break"] = map.pitch_break;
  for (size_t i = 0; i < mc.parameters.size(); ++i)
    SetPath(&j, mc.parameters[i].path, ValueJson(mc.parameters[i].path, values[i]));
  return j;
}

// ParseConfig and the input channel's realisation (which ParseConfig leaves to the loop).
CaseConfig ParsePointCase(const Json& j) {
  CaseConfig c = ParseConfig(j);
  (void)InputChannel::FromParams(c.input);
  return c;
}

bool Dispersed(const MonteCarloParams& mc, const std::string& path) {
  return std::any_of(mc.parameters.begin(), mc.parameters.end(),
                     [&](const UncertainParameter& p) { return p.path == path; });
}

template <class F>
void ParallelFor(size_t n, int threads, const F& body) {
  auto parallel = [&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i) body(i);
                      });
  };
  if (threads == 1) {
    for (size_t i = 0; i < n; ++i) body(i);
  } else if (threads <= 0) {
    parallel();
  } else {
    tbb::task_arena arena(threads);
    arena.execute(parallel);
  }
}

UncertainParameter ReadParameter(JsonReader r, const std::vector<std::string>& paths) {
  UncertainParameter p;
  if (r.Has("$comment")) r.Raw("$comment");
  p.path = r.String("path");
  if (std::find(paths.begin(), paths.end(), p.path) == paths.end()) {
    std::string all;
    for (const auto& s : paths) all += (all.empty() ? "" : ", ") + s;
    throw ConfigError(r.PathOf("path"), r.PathOf("path") + ": \"" + p.path +
                                            "\" is not a parameter that can be dispersed (one of " +
                                            all + ")");
  }
  const std::string d = r.Choice("distribution", {"normal", "uniform", "loguniform", "bernoulli"});
  const bool is_break = p.path == kPitchBreak;
  RequireThat((d == "bernoulli") == is_break, r.PathOf("distribution"),
              is_break ? "plant.pitch_break is on or off: its distribution is \"bernoulli\""
                       : "\"bernoulli\" is for plant.pitch_break only (" + p.path +
                             " is a number: normal, uniform or loguniform)");
  auto finite = [&](const std::string& key) {
    const double v = r.Number(key);
    Require(std::isfinite(v), r.PathOf(key), v, r.PathOf(key) + " finite");
    return v;
  };
  if (d == "normal") {
    p.distribution = Distribution::kNormal;
    p.mean = finite("mean");
    p.sigma = r.Positive("sigma");
    Require(std::isfinite(p.sigma), r.PathOf("sigma"), p.sigma, r.PathOf("sigma") + " finite");
    if (r.Has("truncation")) {
      const std::vector<double> t = r.Numbers("truncation", 2);
      const std::string f = r.PathOf("truncation");
      RequireThat(std::isfinite(t[0]) && std::isfinite(t[1]) && t[0] < t[1], f,
                  "expected [lower, upper] with lower < upper, both finite");
      RequireThat(t[0] <= p.mean && p.mean <= t[1], f,
                  "the mean " + FormatNumber(p.mean) + " lies outside [" + FormatNumber(t[0]) +
                      ", " + FormatNumber(t[1]) + "]");
      // Phi at the ends must leave room for the draws: at most 8 sigma from the mean.
      RequireThat((p.mean - t[0]) / p.sigma <= 8.0 || (t[1] - p.mean) / p.sigma <= 8.0, f,
                  "both ends more than 8 sigma from the mean: drop the truncation");
      p.truncated = true;
      p.min = t[0];
      p.max = t[1];
    }
  } else if (d == "uniform" || d == "loguniform") {
    p.distribution = d == "uniform" ? Distribution::kUniform : Distribution::kLogUniform;
    p.min = finite("min");
    p.max = finite("max");
    Require(p.min < p.max, r.PathOf("min"), p.min, r.PathOf("min") + " < " + r.PathOf("max"));
    if (d == "loguniform")
      Require(p.min > 0.0, r.PathOf("min"), p.min, r.PathOf("min") + " > 0 (loguniform)");
    // The quantiles take max - min (uniform) or max / min (loguniform): both must be finite.
    const double span = d == "uniform" ? p.max - p.min : p.max / p.min;
    Require(std::isfinite(span), r.PathOf("max"), p.max,
            d == "uniform" ? r.PathOf("max") + " - " + r.PathOf("min") + " finite"
                           : r.PathOf("max") + " / " + r.PathOf("min") + " finite");
  } else {
    p.distribution = Distribution::kBernoulli;
    p.p = r.Number("p");
    Require(p.p >= 0.0 && p.p <= 1.0, r.PathOf("p"), p.p, "0 <= " + r.PathOf("p") + " <= 1");
  }
  r.Finish();
  return p;
}

}  // namespace

const char* Name(Distribution d) {
  switch (d) {
    case Distribution::kNormal:
      return "normal";
    case Distribution::kUniform:
      return "uniform";
    case Distribution::kLogUniform:
      return "loguniform";
    case Distribution::kBernoulli:
      return "bernoulli";
  }
  return "?";
}

double UncertainParameter::Quantile(double u) const {
  switch (distribution) {
    case Distribution::kUniform:
      return min + (max - min) * u;
    case Distribution::kLogUniform:
      return min * std::exp(std::log(max / min) * u);
    case Distribution::kBernoulli:
      return u < p ? 1.0 : 0.0;
    case Distribution::kNormal:
      break;
  }
  if (!truncated) return mean + sigma * NormalQuantile(u);
  // Inverse CDF of the truncated normal, in the tail where Phi keeps its precision: a
  // truncation above the mean is drawn as the mirror image of one below it.
  const double za = (min - mean) / sigma, zb = (max - mean) / sigma;
  const bool mirror = za > -zb;  // more room above: work on -z
  const double lo = mirror ? -zb : za, hi = mirror ? -za : zb;
  const double pa = NormalCdf(lo), pb = NormalCdf(hi);
  const double z = NormalQuantile(pa + (pb - pa) * (mirror ? 1.0 - u : u));
  const double x = mean + sigma * (mirror ? -z : z);
  return std::clamp(x, min, max);
}

std::pair<double, double> UncertainParameter::Box(double box_sigmas) const {
  if (distribution == Distribution::kBernoulli) return {0.0, 1.0};
  if (distribution == Distribution::kNormal && !truncated)
    return {mean - box_sigmas * sigma, mean + box_sigmas * sigma};
  return {min, max};
}

double UncertainParameter::FromUnit(double s, double box_sigmas) const {
  s = std::clamp(s, 0.0, 1.0);
  if (distribution == Distribution::kBernoulli) return s < 0.5 ? 0.0 : 1.0;
  const auto [lo, hi] = Box(box_sigmas);
  if (s == 0.0) return lo;
  if (s == 1.0) return hi;
  if (distribution == Distribution::kLogUniform) return lo * std::exp(std::log(hi / lo) * s);
  return lo + (hi - lo) * s;
}

std::string UncertainParameter::Describe() const {
  std::ostringstream os;
  os << path << " ~ " << Name(distribution) << "(";
  switch (distribution) {
    case Distribution::kNormal:
      os << "mean " << FormatNumber(mean) << ", sigma " << FormatNumber(sigma) << ")";
      if (truncated)
        os << " truncated to [" << FormatNumber(min) << ", " << FormatNumber(max) << "]";
      break;
    case Distribution::kUniform:
    case Distribution::kLogUniform:
      os << FormatNumber(min) << ", " << FormatNumber(max) << ")";
      break;
    case Distribution::kBernoulli:
      os << "p " << FormatNumber(p) << ")";
      break;
  }
  return os.str();
}

std::vector<std::string> UncertainPaths(const CaseConfig& cfg) {
  std::vector<std::string> paths = {"plant.Za",
                                    "plant.Zq",
                                    "plant.Ma",
                                    "plant.Mq",
                                    "plant.Ze",
                                    "plant.Me",
                                    "plant.lambda",
                                    "plant.alpha_break_deg",
                                    "plant.pitch_break_Ma0",
                                    "plant.eta_bias",
                                    kPitchBreak,
                                    "input.tau"};
  for (const char* key : {"num", "den"}) {
    const size_t n = key[0] == 'n' ? cfg.input.actuator.num.size() : cfg.input.actuator.den.size();
    for (size_t i = 0; i < n; ++i)
      paths.push_back("input.actuator." + std::string(key) + "[" + std::to_string(i) + "]");
  }
  return paths;
}

MonteCarloParams ReadMonteCarloParams(const CaseConfig& cfg) {
  RequireThat(!cfg.montecarlo.empty(), "montecarlo",
              "missing: the config has no montecarlo section (configs/README.md)");
  const MapParams map = ReadMapParams(cfg);
  MonteCarloParams p;
  p.controllers = map.controllers;
  JsonReader r(cfg.montecarlo, "montecarlo");
  if (r.Has("$comment")) r.Raw("$comment");
  if (r.Has("max_samples")) {
    const double m = r.Number("max_samples");
    Require(m >= 1 && m <= 1e9 && m == std::floor(m), "montecarlo.max_samples", m,
            "montecarlo.max_samples an integer in [1, 1e9]");
    p.max_samples = static_cast<long>(m);
  }
  const double samples = r.Number("samples");
  Require(samples >= 1 && samples <= static_cast<double>(p.max_samples) &&
              samples == std::floor(samples),
          "montecarlo.samples", samples,
          "montecarlo.samples an integer in [1, montecarlo.max_samples = " +
              std::to_string(p.max_samples) + "]");
  p.samples = static_cast<long>(samples);
  const double seed = r.Number("seed");
  Require(seed >= 0 && seed <= 9007199254740992.0 && seed == std::floor(seed), "montecarlo.seed",
          seed, "montecarlo.seed an integer in [0, 2^53]");
  p.seed = static_cast<std::uint64_t>(seed);
  if (r.Has("tuning_command")) p.tuning_command = r.Bool("tuning_command");
  if (r.Has("controllers")) {
    const Json& c = r.Raw("controllers");
    RequireThat(c.is_array() && !c.empty(), "montecarlo.controllers",
                "expected a non-empty array of controller names");
    std::string list;
    for (const Json& k : c) {
      RequireThat(k.is_string(), "montecarlo.controllers", "expected controller names");
      list += (list.empty() ? "" : ",") + k.get<std::string>();
    }
    p.controllers = ParseControllerList(list, "montecarlo.controllers");
  }
  if (r.Has("box_sigmas")) {
    p.box_sigmas = r.Positive("box_sigmas");
    Require(p.box_sigmas <= 8.0, "montecarlo.box_sigmas", p.box_sigmas,
            "montecarlo.box_sigmas <= 8");
  }
  if (r.Has("worst_samples")) {
    p.worst_samples = r.Integer("worst_samples");
    Require(p.worst_samples >= 1 && p.worst_samples <= 1000, "montecarlo.worst_samples",
            p.worst_samples, "1 <= montecarlo.worst_samples <= 1000");
  }
  if (r.Has("worst_case")) {
    p.worst_case = r.Raw("worst_case");
    RequireThat(p.worst_case.is_object(), "montecarlo.worst_case", "expected an object");
  }
  const Json& params = r.Raw("parameters");
  RequireThat(params.is_array() && !params.empty(), "montecarlo.parameters",
              "expected a non-empty array of uncertain parameters");
  const std::vector<std::string> paths = UncertainPaths(cfg);
  std::set<std::string> seen;
  for (size_t i = 0; i < params.size(); ++i) {
    const std::string field = "montecarlo.parameters[" + std::to_string(i) + "]";
    UncertainParameter u = ReadParameter(JsonReader(params[i], field), paths);
    RequireThat(seen.insert(u.path).second, field + ".path", u.path + " is dispersed twice");
    p.parameters.push_back(u);
  }
  r.Finish();
  // Every draw must be a valid case: the ends of each support, set alone (the rules of the
  // plant and input sections are intervals, so the ends cover every value between them).
  for (size_t i = 0; i < p.parameters.size(); ++i) {
    const UncertainParameter& u = p.parameters[i];
    if (u.distribution == Distribution::kBernoulli) continue;
    for (double end : {u.Quantile(kUniformMin), u.Quantile(kUniformMax)}) {
      Json j = cfg.resolved;
      j["plant"]["pitch_break"] = map.pitch_break;
      SetPath(&j, u.path, end);
      try {
        ParsePointCase(j);
      } catch (const ConfigError& e) {
        throw ConfigError("montecarlo.parameters[" + std::to_string(i) + "]",
                          "montecarlo.parameters[" + std::to_string(i) + "]: " + u.Describe() +
                              " reaches " + u.path + " = " + FormatNumber(end) +
                              ", which the case refuses: " + e.what());
      }
    }
  }
  return p;
}

Json ToJson(const MonteCarloParams& p) {
  Json params = Json::array();
  for (const auto& u : p.parameters) {
    Json j{{"path", u.path}, {"distribution", Name(u.distribution)}};
    switch (u.distribution) {
      case Distribution::kNormal:
        j["mean"] = u.mean;
        j["sigma"] = u.sigma;
        if (u.truncated) j["truncation"] = {u.min, u.max};
        break;
      case Distribution::kUniform:
      case Distribution::kLogUniform:
        j["min"] = u.min;
        j["max"] = u.max;
        break;
      case Distribution::kBernoulli:
        j["p"] = u.p;
        break;
    }
    j["describe"] = u.Describe();
    params.push_back(j);
  }
  Json ctrl = Json::array();
  for (auto k : p.controllers) ctrl.push_back(Name(k));
  return Json{{"parameters", params},
              {"samples", p.samples},
              {"seed", p.seed},
              {"tuning_command", p.tuning_command},
              {"controllers", ctrl},
              {"box_sigmas", p.box_sigmas},
              {"worst_samples", p.worst_samples},
              {"max_samples", p.max_samples},
              {"worst_case", p.worst_case}};
}

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

double SampleUniform(std::uint64_t seed, std::uint64_t k, std::uint64_t j) {
  return UnitFromBits(SplitMix64(SplitMix64(SplitMix64(seed) ^ k) ^ j));
}

double UnitFromBits(std::uint64_t x) { return (static_cast<double>(x >> 12) + 0.5) * 0x1.0p-52; }

std::vector<double> DrawSample(const MonteCarloParams& mc, std::uint64_t seed, std::uint64_t k) {
  std::vector<double> v(mc.parameters.size());
  for (size_t j = 0; j < v.size(); ++j) v[j] = mc.parameters[j].Quantile(SampleUniform(seed, k, j));
  return v;
}

DispersedPoint MakePoint(const CaseConfig& cfg, const MapParams& map, const MonteCarloParams& mc,
                         const std::vector<double>& values) {
  if (values.size() != mc.parameters.size())
    throw std::logic_error("MakePoint: one value per uncertain parameter");
  DispersedPoint pt;
  pt.values = values;
  if (!Dispersed(mc, kPitchBreak)) pt.overrides.push_back(Override(kPitchBreak, map.pitch_break));
  for (size_t i = 0; i < values.size(); ++i)
    pt.overrides.push_back(Override(mc.parameters[i].path, values[i]));
  pt.command = StepCommand(map.step_time, map.step_amplitude).Describe();
  return pt;
}

DispersedResult EvaluatePoint(const CaseConfig& cfg, const MapParams& map,
                              const MonteCarloParams& mc,
                              const std::vector<ControllerKind>& controllers,
                              const std::vector<double>& values, std::uint64_t index) {
  DispersedResult res;
  res.index = index;
  res.point = MakePoint(cfg, map, mc, values);
  try {
    const CaseConfig step = ParsePointCase(PointJson(cfg, map, mc, values, true));
    std::optional<CaseConfig> tune;
    std::optional<DesiredResponse> des;
    if (mc.tuning_command) {
      tune = ParsePointCase(PointJson(cfg, map, mc, values, false));
      des = RequireDesired(
          *tune, tune->command.Sample(tune->sim.dt, StepsFor(tune->sim.horizon, tune->sim.dt)));
    }
    std::vector<DispersedOutcome> outs;
    for (ControllerKind k : controllers) {
      DispersedOutcome o;
      o.step = EvaluateStep(step, map, ClosedLoop(step, k, step.plant, step.input.tau),
                            map.step_amplitude);
      if (tune) {
        const CostTerms c = TuningCost(*tune, k, *des);
        o.J = c.J;
        o.J_diverged = c.diverged;
      }
      outs.push_back(o);
    }
    res.outcomes = std::move(outs);
  } catch (const ConfigError& e) {
    res.point.error = e.what();
    res.outcomes.clear();
  }
  return res;
}

std::vector<DispersedResult> EvaluatePointBatch(const CaseConfig& cfg, const MapParams& map,
                                                const MonteCarloParams& mc,
                                                const std::vector<ControllerKind>& controllers,
                                                const std::vector<std::vector<double>>& values,
                                                const std::vector<std::uint64_t>& indices) {
  if (values.size() != indices.size())
    throw std::logic_error("EvaluatePointBatch: one index per point");
  const size_t n = values.size();
  auto one_by_one = [&] {
    std::vector<DispersedResult> out;
    for (size_t i = 0; i < n; ++i)
      out.push_back(EvaluatePoint(cfg, map, mc, controllers, values[i], indices[i]));
    return out;
  };
  if (n < 2) return one_by_one();
  std::vector<DispersedResult> out(n);
  std::vector<std::optional<CaseConfig>> steps(n);
  try {
    for (size_t i = 0; i < n; ++i) {
      out[i].index = indices[i];
      out[i].point = MakePoint(cfg, map, mc, values[i]);
      try {
        steps[i] = ParsePointCase(PointJson(cfg, map, mc, values[i], true));
      } catch (const ConfigError& e) {
        out[i].point.error = e.what();  // as EvaluatePoint records it
      }
    }
    for (size_t i = 0; i < n; ++i) {
      if (!steps[i]) continue;
      out[i].outcomes.assign(controllers.size(), DispersedOutcome{});
      if (!mc.tuning_command) continue;
      // The tuning command's cost runs one by one, as EvaluatePoint runs them.
      const CaseConfig tune = ParsePointCase(PointJson(cfg, map, mc, values[i], false));
      const DesiredResponse des = RequireDesired(
          tune, tune.command.Sample(tune.sim.dt, StepsFor(tune.sim.horizon, tune.sim.dt)));
      for (size_t k = 0; k < controllers.size(); ++k) {
        const CostTerms c = TuningCost(tune, controllers[k], des);
        out[i].outcomes[k].J = c.J;
        out[i].outcomes[k].J_diverged = c.diverged;
      }
    }
    std::vector<const CaseConfig*> cases;
    for (const auto& c : steps)
      if (c) cases.push_back(&*c);
    for (size_t k = 0; k < controllers.size(); ++k) {
      std::vector<ClosedLoop> loops;
      loops.reserve(cases.size());
      std::vector<const ClosedLoop*> lanes;
      for (const CaseConfig* c : cases) {
        loops.emplace_back(*c, controllers[k], c->plant, c->input.tau);
        lanes.push_back(&loops.back());
      }
      const std::vector<CellOutcome> o = EvaluateSteps(cases, map, lanes, map.step_amplitude);
      for (size_t i = 0, j = 0; i < n; ++i)
        if (steps[i]) out[i].outcomes[k].step = o[j++];
    }
  } catch (...) {
    // Whatever a point throws (a ConfigError of its tuning case, cases that cannot share
    // kernels), EvaluatePoint of each point records or throws it as it does alone.
    CountBatchFallback();
    return one_by_one();
  }
  return out;
}

namespace {

// Result i of `rows` is EvaluatePoint of points(i) with index index(i), in chunks of
// BestBatchWidth() points (EvaluatePointBatch), the chunks as parallel tasks.
template <class Point, class Index>
std::vector<DispersedResult> EvaluateInChunks(const CaseConfig& cfg, const MapParams& map,
                                              const MonteCarloParams& mc,
                                              const std::vector<ControllerKind>& controllers,
                                              size_t n, const Point& point, const Index& index,
                                              const MonteCarloOptions& options) {
  std::vector<DispersedResult> rows(n);
  const size_t width = static_cast<size_t>(BestBatchWidth());
  std::atomic<size_t> done{0};
  ParallelFor((n + width - 1) / width, options.threads, [&](size_t chunk) {
    const size_t begin = chunk * width, end = std::min(n, begin + width);
    std::vector<std::vector<double>> values;
    std::vector<std::uint64_t> indices;
    for (size_t i = begin; i < end; ++i) {
      values.push_back(point(i));
      indices.push_back(index(i));
    }
    std::vector<DispersedResult> r = EvaluatePointBatch(cfg, map, mc, controllers, values, indices);
    for (size_t i = begin; i < end; ++i) {
      rows[i] = std::move(r[i - begin]);
      const size_t d = ++done;
      if (options.progress) options.progress(d, n);
    }
  });
  return rows;
}

}  // namespace

std::vector<DispersedResult> EvaluateSamples(const CaseConfig& cfg, const MapParams& map,
                                             const MonteCarloParams& mc,
                                             const std::vector<ControllerKind>& controllers,
                                             std::uint64_t seed,
                                             const std::vector<std::uint64_t>& indices,
                                             const MonteCarloOptions& options) {
  RequireThat(!controllers.empty(), "--controllers", "no controller given");
  return EvaluateInChunks(
      cfg, map, mc, controllers, indices.size(),
      [&](size_t i) { return DrawSample(mc, seed, indices[i]); },
      [&](size_t i) { return indices[i]; }, options);
}

std::vector<DispersedResult> EvaluatePoints(const CaseConfig& cfg, const MapParams& map,
                                            const MonteCarloParams& mc,
                                            const std::vector<ControllerKind>& controllers,
                                            const std::vector<std::vector<double>>& points,
                                            const MonteCarloOptions& options) {
  return EvaluateInChunks(
      cfg, map, mc, controllers, points.size(), [&](size_t i) { return points[i]; },
      [&](size_t i) { return static_cast<std::uint64_t>(i); }, options);
}

const char* Name(Objective o) {
  switch (o) {
    case Objective::kOvershoot:
      return "overshoot";
    case Objective::kSettle1:
      return "settle1";
    case Objective::kJ:
      return "J";
  }
  return "?";
}

Objective ParseObjective(const std::string& name, const std::string& field) {
  for (Objective o : {Objective::kOvershoot, Objective::kJ, Objective::kSettle1})
    if (name == Name(o)) return o;
  throw ConfigError(
      field, field + " = \"" + name + "\" violates " + field + " in {overshoot, J, settle1}");
}

double ObjectiveValue(Objective o, const DispersedOutcome& out, const MapParams& map) {
  const CellOutcome& s = out.step;
  if (o == Objective::kJ) {
    if (!out.J) throw std::logic_error("ObjectiveValue: J needs montecarlo.tuning_command");
    return *out.J;  // already 1e6 (2 - t_end / T) when diverged
  }
  if (s.status == SimStatus::kDiverged || s.metrics.diverged)
    return 1e6 * (2.0 - s.t_end / map.horizon());
  if (o == Objective::kOvershoot) return s.metrics.overshoot;
  return s.metrics.settled1() ? s.metrics.settle1_s : 2.0 * map.after_step;
}

std::pair<double, double> LevelStatistics::Interval(int l, double confidence) const {
  if (samples == 0) return {0.0, 1.0};
  return ClopperPearson(counts.at(l), samples, confidence);
}

double LevelStatistics::Fraction(int l) const {
  return samples == 0 ? 0.0 : static_cast<double>(counts.at(l)) / static_cast<double>(samples);
}

LevelStatistics CountLevels(const std::vector<DispersedResult>& rows, size_t controller) {
  LevelStatistics s;
  for (const DispersedResult& r : rows) {
    if (!r.ok()) continue;
    const CellOutcome& o = r.outcomes.at(controller).step;
    ++s.counts[std::clamp(o.level, 1, 4) - 1];
    ++s.samples;
    s.diverged += o.status == SimStatus::kDiverged;
  }
  return s;
}

std::vector<double> OvershootRankCorrelations(const std::vector<DispersedResult>& rows,
                                              size_t controller) {
  std::vector<double> os;
  std::vector<std::vector<double>> x(rows.empty() ? 0 : rows.front().point.values.size());
  for (const DispersedResult& r : rows) {
    if (!r.ok()) continue;
    const CellOutcome& o = r.outcomes.at(controller).step;
    os.push_back(o.status == SimStatus::kDiverged || o.metrics.diverged ? INFINITY
                                                                        : o.metrics.overshoot);
    for (size_t j = 0; j < r.point.values.size(); ++j) x[j].push_back(r.point.values[j]);
  }
  std::vector<double> rho(x.size(), 0.0);
  if (os.size() < 2) return rho;
  for (size_t j = 0; j < x.size(); ++j) rho[j] = SpearmanCorrelation(x[j], os);
  return rho;
}

}  // namespace adaptune
