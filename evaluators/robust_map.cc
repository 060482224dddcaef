#include "adaptune/evaluators/robust_map.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "adaptune/evaluators/hq_criteria.h"
#include "adaptune/src/remote_batch.h"

namespace adaptune {
namespace {

const char* kAmplitude = "step.amplitude";

// Like RequireThat, but `message` is the whole message (it already names the field).
void Check(bool ok, const std::string& path, const std::string& message) {
  if (!ok) throw ConfigError(path, message);
}
const char* kPitchBreak = "plant.pitch_break";

std::string AllowedPaths() {
  std::string s;
  for (const auto& p : MapAxisPaths()) {
    s += s.empty() ? "" : ", ";
    s += p;
  }
  return s;
}

void RequireKnownPath(const std::string& path, const std::string& label,
                      const std::string& error_path) {
  const auto& all = MapAxisPaths();
  Check(std::find(all.begin(), all.end(), path) != all.end(), error_path,
        label + ": unknown parameter \"" + path + "\" (one of " + AllowedPaths() + ")");
}

// Rounds v to 12 significant digits of `scale` through its decimal text, so that the value
// the map uses is exactly the value its `--set` override reads back.
double Snap(double v, double scale) {
  if (!(scale > 0.0)) return v;
  const int decimals = std::clamp(11 - static_cast<int>(std::floor(std::log10(scale))), 0, 320);
  char buf[512];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  const double s = std::strtod(buf, nullptr);
  return s == 0.0 ? 0.0 : s;  // no negative zero
}

void RequireIncreasing(const MapAxis& a, const std::string& error_path) {
  for (size_t i = 1; i < a.values.size(); ++i)
    Check(a.values[i] > a.values[i - 1], error_path,
          error_path + ": values must be strictly increasing (" + FormatNumber(a.values[i - 1]) +
              " then " + FormatNumber(a.values[i]) + ")");
}

// Reads a number (or, for the pitch break, false/true) from CLI text.
double ParseValue(const std::string& text, const std::string& path, const std::string& label,
                  const std::string& what) {
  if (path == kPitchBreak) {
    if (text == "false" || text == "off") return 0.0;
    if (text == "true" || text == "on") return 1.0;
  }
  size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::logic_error&) {
    used = 0;
  }
  Check(used > 0 && used == text.size() && std::isfinite(v), "--axis",
        label + ": " + what + " \"" + text + "\" is not a finite number");
  return v;
}

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::stringstream ss(s);
  while (std::getline(ss, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

void SetField(const std::string& path, double v, MapCell* cell) {
  ShortPeriodCoefficients& c = cell->truth.coef;
  if (path == "plant.Za") {
    c.Za = v;
  } else if (path == "plant.Zq") {
    c.Zq = v;
  } else if (path == "plant.Ma") {
    c.Ma = v;
  } else if (path == "plant.Mq") {
    c.Mq = v;
  } else if (path == "plant.Ze") {
    c.Ze = v;
  } else if (path == "plant.Me") {
    c.Me = v;
  } else if (path == "plant.lambda") {
    cell->truth.lambda = v;
  } else if (path == kPitchBreak) {
    cell->truth.pitch_break = v != 0.0;
  } else if (path == kAmplitude) {
    cell->amplitude = v;
  } else {
    throw std::logic_error("map axis path not handled: " + path);
  }
}

}  // namespace

const std::vector<std::string>& MapAxisPaths() {
  static const std::vector<std::string> paths = {
      "plant.Za", "plant.Zq",     "plant.Ma",          "plant.Mq",      "plant.Ze",
      "plant.Me", "plant.lambda", "plant.pitch_break", "step.amplitude"};
  return paths;
}

std::string MapAxis::Spec() const {
  std::string s = path + "=";
  if (range) return s + FormatNumber(min) + ":" + FormatNumber(max) + ":" + std::to_string(points);
  for (size_t i = 0; i < values.size(); ++i) {
    s += i ? "," : "";
    s += FormatNumber(values[i]);
  }
  return s;
}

// Per axis, whatever map.max_cells allows: a guard on the allocation of one axis' values.
constexpr int kMaxAxisPoints = 1000000;

MapAxis RangeAxis(const std::string& path, double min, double max, int points,
                  const std::string& label) {
  RequireKnownPath(path, label, label);
  Check(points >= 2, label,
        label + ": points = " + std::to_string(points) + " violates points >= 2");
  Check(points <= kMaxAxisPoints, label,
        label + ": points = " + std::to_string(points) + " violates points <= " +
            std::to_string(kMaxAxisPoints) + " (an axis; a map is at most map.max_cells cells)");
  Check(std::isfinite(min) && std::isfinite(max), label, label + ": min and max must be finite");
  Check(min < max, label,
        label + ": min = " + FormatNumber(min) + " violates min < max = " + FormatNumber(max));
  MapAxis a;
  a.path = path;
  a.range = true;
  a.min = min;
  a.max = max;
  a.points = points;
  const double scale = std::max(std::abs(min), std::abs(max));
  a.values.resize(points);
  for (int i = 0; i < points; ++i) {
    if (i == 0) {
      a.values[i] = min;
    } else if (i == points - 1) {
      a.values[i] = max;
    } else {
      a.values[i] = Snap(min + (max - min) * (static_cast<double>(i) / (points - 1)), scale);
    }
  }
  RequireIncreasing(a, label);
  return a;
}

MapAxis ListAxis(const std::string& path, const std::vector<double>& values,
                 const std::string& label) {
  RequireKnownPath(path, label, label);
  Check(values.size() >= 2, label,
        label + ": points = " + std::to_string(values.size()) +
            " violates points >= 2 (a fixed value is a --set)");
  MapAxis a;
  a.path = path;
  a.values = values;
  a.points = static_cast<int>(values.size());
  for (double v : values) Check(std::isfinite(v), label, label + ": values must be finite");
  RequireIncreasing(a, label);
  a.min = values.front();
  a.max = values.back();
  return a;
}

MapAxis ParseAxisSpec(const std::string& spec) {
  const auto eq = spec.find('=');
  Check(eq != std::string::npos && eq > 0, "--axis",
        "--axis \"" + spec + "\" is not of the form PATH=MIN:MAX:N or PATH=v1,v2,...");
  const std::string path = spec.substr(0, eq);
  const std::string rest = spec.substr(eq + 1);
  const std::string label = "--axis " + path;
  RequireKnownPath(path, "--axis", "--axis");
  if (rest.find(':') != std::string::npos) {
    const auto parts = Split(rest, ':');
    Check(parts.size() == 3, "--axis", label + ": \"" + rest + "\" is not of the form MIN:MAX:N");
    const double min = ParseValue(parts[0], path, label, "min");
    const double max = ParseValue(parts[1], path, label, "max");
    size_t used = 0;
    long n = 0;
    try {
      n = std::stol(parts[2], &used);
    } catch (const std::logic_error&) {
      used = 0;
    }
    Check(used > 0 && used == parts[2].size(), "--axis",
          label + ": points \"" + parts[2] + "\" is not an integer");
    Check(n >= 2, "--axis", label + ": points = " + parts[2] + " violates points >= 2");
    Check(n <= kMaxAxisPoints, "--axis",
          label + ": points = " + parts[2] + " violates points <= " +
              std::to_string(kMaxAxisPoints) + " (an axis; a map is at most map.max_cells cells)");
    return RangeAxis(path, min, max, static_cast<int>(n), label);
  }
  std::vector<double> values;
  for (const auto& item : Split(rest, ','))
    values.push_back(ParseValue(item, path, label, "value"));
  return ListAxis(path, values, label);
}

MapAxis ReadAxis(JsonReader r) {
  const std::string path = r.String("path");
  const std::string label = r.path();
  RequireKnownPath(path, label, r.PathOf("path"));
  MapAxis a;
  if (r.Has("values")) {
    const Json& v = r.Raw("values");
    RequireThat(v.is_array(), r.PathOf("values"), "expected an array");
    std::vector<double> values;
    for (size_t i = 0; i < v.size(); ++i) {
      const std::string p = r.PathOf("values") + "[" + std::to_string(i) + "]";
      if (path == kPitchBreak && v[i].is_boolean()) {
        values.push_back(v[i].get<bool>() ? 1.0 : 0.0);
      } else {
        RequireThat(v[i].is_number(), p, "expected a number");
        values.push_back(v[i].get<double>());
      }
    }
    a = ListAxis(path, values, label);
  } else {
    const double min = r.Number("min");
    const double max = r.Number("max");
    const int points = r.Integer("points");
    a = RangeAxis(path, min, max, points, label);
  }
  r.Finish();
  return a;
}

Json ToJson(const MapAxis& a) {
  Json j{{"path", a.path}, {"values", a.values}, {"spec", a.Spec()}, {"points", a.points}};
  if (a.range) {
    j["min"] = a.min;
    j["max"] = a.max;
  }
  return j;
}

std::vector<ControllerKind> ParseControllerList(const std::string& list, const std::string& field) {
  std::vector<ControllerKind> out = ParseControllers(list, field);
  Check(std::find(out.begin(), out.end(), ControllerKind::kDesired) == out.end(), field,
        field + ": \"desired\" ignores the plant; registered controllers only");
  return out;
}

MapParams ReadMapParams(const CaseConfig& cfg) {
  MapParams p;
  JsonReader r(cfg.map, "map");
  if (r.Has("$comment")) r.Raw("$comment");
  p.step_time = r.NonNegative("step_time");
  p.step_amplitude = r.Number("step_amplitude");
  RequireThat(p.step_amplitude != 0.0, "map.step_amplitude", "must be non-zero");
  p.after_step = r.Positive("after_step");
  Require(p.after_step >= 10 * cfg.sim.dt, "map.after_step", p.after_step,
          "map.after_step >= 10 sim.dt");
  cfg.sim.CheckHorizon(p.horizon(), "map.step_time + map.after_step");
  p.pitch_break = r.Bool("pitch_break");
  if (r.Has("max_cells")) {
    p.max_cells = r.Integer("max_cells");
    Require(p.max_cells >= 1, "map.max_cells", static_cast<double>(p.max_cells),
            "map.max_cells >= 1");
  }
  if (r.Has("controllers")) {
    const Json& c = r.Raw("controllers");
    RequireThat(c.is_array() && !c.empty(), "map.controllers",
                "expected a non-empty array of controller names");
    std::string list;
    for (size_t i = 0; i < c.size(); ++i) {
      RequireThat(c[i].is_string(), "map.controllers[" + std::to_string(i) + "]",
                  "expected a string");
      {
        list += i ? "," : "";
        list += c[i].get<std::string>();
      }
    }
    p.controllers = ParseControllerList(list, "map.controllers");
  }
  {
    JsonReader g = r.Object("grids");
    const Json& grids = r.Raw("grids");
    RequireThat(!grids.empty(), "map.grids", "expected at least one named grid");
    for (auto it = grids.begin(); it != grids.end(); ++it) {
      const std::string gpath = g.PathOf(it.key());
      const Json& axes = g.Raw(it.key());
      RequireThat(axes.is_array() && !axes.empty(), gpath, "expected a non-empty array of axes");
      std::vector<MapAxis> grid;
      for (size_t i = 0; i < axes.size(); ++i)
        grid.push_back(ReadAxis(JsonReader(axes[i], gpath + "[" + std::to_string(i) + "]")));
      p.grids[it.key()] = grid;
    }
    g.Finish();
  }
  if (r.Has("criterion")) p.criterion = ParseHqCriterion(r.String("criterion"), "map.criterion");
  p.default_grid = r.String("default_grid");
  RequireThat(p.grids.count(p.default_grid) == 1, "map.default_grid",
              "\"" + p.default_grid + "\" is not a key of map.grids");
  r.Finish();
  for (const auto& [name, grid] : p.grids) ValidateAxes(cfg, p, grid, "map.grids." + name);
  return p;
}

Json ToJson(const MapParams& p) {
  Json grids = Json::object();
  for (const auto& [name, axes] : p.grids) {
    Json a = Json::array();
    for (const auto& ax : axes) a.push_back(ToJson(ax));
    grids[name] = a;
  }
  Json ctrl = Json::array();
  for (auto k : p.controllers) ctrl.push_back(Name(k));
  Json j{{"step_time", p.step_time},
         {"step_amplitude", p.step_amplitude},
         {"after_step", p.after_step},
         {"horizon_s", p.horizon()},
         {"pitch_break", p.pitch_break},
         {"controllers", ctrl},
         {"grids", grids},
         {"default_grid", p.default_grid},
         {"max_cells", p.max_cells}};
  if (p.criterion) j["criterion"] = Name(*p.criterion);
  return j;
}

void ValidateAxes(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                  const std::string& label) {
  Check(!axes.empty(), label, label + ": no axis given");
  std::set<std::string> seen;
  double cells = 1.0;
  for (const MapAxis& a : axes) {
    RequireKnownPath(a.path, label, label);
    Check(seen.insert(a.path).second, label, label + ": " + a.path + " given twice");
    Check(a.values.size() >= 2, label, label + ": " + a.path + " needs at least 2 values");
    cells *= static_cast<double>(a.values.size());
  }
  // The cell count first: a huge grid is refused before its values are checked one by one.
  char count[64];
  std::snprintf(count, sizeof count, "%.0f", cells);
  Check(cells <= static_cast<double>(p.max_cells), label,
        label + ": " + std::string(count) + " cells violates cells <= map.max_cells = " +
            std::to_string(p.max_cells) + " (raise it with --set map.max_cells=N)");
  for (const MapAxis& a : axes) {
    for (double v : a.values) {
      const std::string what = label + " " + a.path + " = " + FormatNumber(v);
      if (a.path == kAmplitude) {
        Check(v != 0.0 && std::isfinite(v), label, what + " violates step.amplitude != 0");
      } else if (a.path == kPitchBreak) {
        Check(v == 0.0 || v == 1.0, label,
              what + " violates plant.pitch_break in {0, 1} (or false/true)");
      } else {
        // The same rules as the config's own plant section (ReadPlant), so that every cell
        // is a valid `--set` of the case.
        Json plant = cfg.resolved.at("plant");
        plant["pitch_break"] = p.pitch_break;
        plant[a.path.substr(6)] = v;
        try {
          ReadPlant(JsonReader(plant, "plant"));
        } catch (const ConfigError& e) {
          throw ConfigError(label, what + " is not admissible: " + e.what());
        }
      }
    }
  }
}

MapCell MakeCell(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                 const std::vector<double>& coords) {
  if (coords.size() != axes.size()) throw std::logic_error("MakeCell: one coordinate per axis");
  MapCell cell;
  cell.coords = coords;
  cell.truth = cfg.plant;
  cell.truth.pitch_break = p.pitch_break;
  cell.amplitude = p.step_amplitude;
  const bool break_on_axis =
      std::any_of(axes.begin(), axes.end(), [](const MapAxis& a) { return a.path == kPitchBreak; });
  if (!break_on_axis)
    cell.overrides.push_back(std::string(kPitchBreak) + "=" + (p.pitch_break ? "true" : "false"));
  for (size_t i = 0; i < axes.size(); ++i) {
    SetField(axes[i].path, coords[i], &cell);
    if (axes[i].path == kPitchBreak) {
      cell.overrides.push_back(std::string(kPitchBreak) + "=" +
                               (coords[i] != 0.0 ? "true" : "false"));
    } else if (axes[i].path != kAmplitude) {
      cell.overrides.push_back(axes[i].path + "=" + FormatNumber(coords[i]));
    }
  }
  cell.command = StepCommand(p.step_time, cell.amplitude).Describe();
  return cell;
}

std::vector<double> NominalCoordinates(const CaseConfig& cfg, const MapParams& p,
                                       const std::vector<MapAxis>& axes) {
  std::vector<double> c;
  for (const MapAxis& a : axes) {
    const ShortPeriodCoefficients& k = cfg.plant.coef;
    const std::string& f = a.path;
    c.push_back(f == "plant.Za"       ? k.Za
                : f == "plant.Zq"     ? k.Zq
                : f == "plant.Ma"     ? k.Ma
                : f == "plant.Mq"     ? k.Mq
                : f == "plant.Ze"     ? k.Ze
                : f == "plant.Me"     ? k.Me
                : f == "plant.lambda" ? cfg.plant.lambda
                : f == kPitchBreak    ? (p.pitch_break ? 1.0 : 0.0)
                                      : p.step_amplitude);
  }
  return c;
}

std::string CellOutcome::Brief() const {
  // Six significant digits: the metrics are multiples of dt = 1 ms up to round-off.
  auto s = [](double v) {
    if (!std::isfinite(v)) return std::string("never");
    std::ostringstream t;
    t << std::setprecision(6) << v << " s";
    return t.str();
  };
  std::ostringstream os;
  os << std::setprecision(4) << "level " << LevelName(level) << " (" << Name(status)
     << "): overshoot " << 100.0 * metrics.overshoot << " %, rise80 " << s(metrics.rise80_s)
     << ", settle5 " << s(metrics.settle5_s) << ", settle1 " << s(metrics.settle1_s);
  return os.str();
}

namespace {

// The sample times exactly as the simulator forms them (t_n = n dt), n = 0..steps.
std::vector<double> SampleTimes(double dt, int steps) {
  std::vector<double> t(steps + 1);
  for (int n = 0; n <= steps; ++n) t[n] = n * dt;
  return t;
}

// A run of `loop` on the step samples `r` at times `t` (precomputed, so that a map shares them
// between runs instead of allocating them per run).
// The outcome of the step run `run` at times `t`.
CellOutcome OutcomeOfRun(const CaseConfig& cfg, const MapParams& p, double amplitude,
                         const SimulationResult& run, const std::vector<double>& t) {
  const std::vector<double>& nz = run.traj.nz;
  CellOutcome out;
  out.status = run.status;
  out.t_end = run.t_end;
  out.metrics = nz.size() == t.size()
                    ? ComputeStepMetrics(t, nz, p.step_time, amplitude, !run.ok())
                    : ComputeStepMetrics(std::vector<double>(t.begin(), t.begin() + nz.size()), nz,
                                         p.step_time, amplitude, !run.ok());
  out.level = HandlingQualityLevel(out.metrics, cfg.levels);
  return out;
}

CellOutcome EvaluateLoopOn(const CaseConfig& cfg, const MapParams& p, const ClosedLoop& loop,
                           double amplitude, const std::vector<double>& r,
                           const std::vector<double>& t) {
  return OutcomeOfRun(cfg, p, amplitude, Simulate(loop, r, OptionsFor(cfg, Record::kNz)), t);
}

ClosedLoop LoopOn(const CaseConfig& cfg, ControllerKind kind, const MapCell& cell) {
  return kind == ControllerKind::kDesired ? DesiredLoop(cfg)
                                          : ClosedLoop(cfg, kind, cell.truth, cfg.input.tau);
}

CellOutcome EvaluateOn(const CaseConfig& cfg, const MapParams& p, ControllerKind kind,
                       const MapCell& cell, const std::vector<double>& r,
                       const std::vector<double>& t) {
  return EvaluateLoopOn(cfg, p, LoopOn(cfg, kind, cell), cell.amplitude, r, t);
}

}  // namespace

CellOutcome EvaluateCell(const CaseConfig& cfg, const MapParams& p, ControllerKind kind,
                         const MapCell& cell) {
  const int steps = StepsFor(p.horizon(), cfg.sim.dt);
  return EvaluateOn(cfg, p, kind, cell,
                    StepCommand(p.step_time, cell.amplitude).Sample(cfg.sim.dt, steps),
                    SampleTimes(cfg.sim.dt, steps));
}

CellOutcome EvaluateStep(const CaseConfig& cfg, const MapParams& p, const ClosedLoop& loop,
                         double amplitude) {
  const int steps = StepsFor(p.horizon(), cfg.sim.dt);
  return EvaluateLoopOn(cfg, p, loop, amplitude,
                        StepCommand(p.step_time, amplitude).Sample(cfg.sim.dt, steps),
                        SampleTimes(cfg.sim.dt, steps));
}

std::vector<CellOutcome> EvaluateSteps(const std::vector<const CaseConfig*>& cfgs,
                                       const MapParams& p,
                                       const std::vector<const ClosedLoop*>& loops,
                                       double amplitude) {
  if (cfgs.size() != loops.size()) throw std::invalid_argument("EvaluateSteps: one case per loop");
  std::vector<CellOutcome> out;
  if (cfgs.empty()) return out;
  const CaseConfig& first = *cfgs[0];
  for (const CaseConfig* c : cfgs)
    if (c->sim.dt != first.sim.dt || c->sim.divergence_nz != first.sim.divergence_nz)
      throw std::invalid_argument("EvaluateSteps: cases with different sim.dt or divergence_nz");
  const int steps = StepsFor(p.horizon(), first.sim.dt);
  const std::vector<double> r = StepCommand(p.step_time, amplitude).Sample(first.sim.dt, steps);
  const std::vector<double> t = SampleTimes(first.sim.dt, steps);
  const std::vector<SimulationResult> runs =
      SimulateBatch(loops, r, OptionsFor(first, Record::kNz));
  for (size_t i = 0; i < runs.size(); ++i)
    out.push_back(OutcomeOfRun(*cfgs[i], p, amplitude, runs[i], t));
  return out;
}

size_t MapResult::num_cells() const {
  size_t n = axes.empty() ? 0 : 1;
  for (const auto& a : axes) n *= a.values.size();
  return n;
}

std::vector<size_t> MapResult::shape() const {
  std::vector<size_t> s;
  for (const auto& a : axes) s.push_back(a.values.size());
  return s;
}

std::vector<size_t> MapResult::Index(size_t k) const {
  std::vector<size_t> idx(axes.size());
  for (size_t i = axes.size(); i-- > 0;) {
    idx[i] = k % axes[i].values.size();
    k /= axes[i].values.size();
  }
  return idx;
}

std::vector<double> MapResult::Coordinates(size_t k) const {
  const auto idx = Index(k);
  std::vector<double> c(axes.size());
  for (size_t i = 0; i < axes.size(); ++i) c[i] = axes[i].values[idx[i]];
  return c;
}

std::array<size_t, 4> MapResult::LevelCounts(size_t c) const {
  std::array<size_t, 4> n{};
  for (const auto& o : outcomes.at(c)) ++n[std::clamp(o.level, 1, 4) - 1];
  return n;
}

size_t MapResult::Diverged(size_t c) const {
  size_t n = 0;
  for (const auto& o : outcomes.at(c)) n += o.status == SimStatus::kDiverged;
  return n;
}

int MapResult::Find(ControllerKind kind) const {
  for (size_t i = 0; i < controllers.size(); ++i)
    if (controllers[i] == kind) return static_cast<int>(i);
  return -1;
}

std::vector<Regression> MapResult::WorseThanBaseline() const {
  std::vector<Regression> out;
  const int b = Find(ControllerKind::kBaseline);
  if (b < 0) return out;
  for (size_t c = 0; c < controllers.size(); ++c) {
    if (!IsAdaptive(controllers[c])) continue;
    for (size_t k = 0; k < num_cells(); ++k) {
      const int lc = outcomes[c][k].level, lb = outcomes[b][k].level;
      if (lc > lb) out.push_back({controllers[c], k, lc, lb});
    }
  }
  return out;
}

std::string MapResult::Brief() const {
  std::ostringstream os;
  os << num_cells() << " cells x " << controllers.size() << " controllers in " << elapsed_s
     << " s:";
  for (size_t c = 0; c < controllers.size(); ++c) {
    const auto n = LevelCounts(c);
    os << (c ? ";" : "") << " " << Name(controllers[c]) << " levels 1/2/3/worse " << n[0] << "/"
       << n[1] << "/" << n[2] << "/" << n[3];
  }
  return os.str();
}

struct MapRunner::State {
  CaseConfig cfg;
  MapParams p;
  std::vector<MapAxis> axes;
  std::vector<ControllerKind> controllers;
  MapResult grid;  // the axes only, for Coordinates
  std::vector<double> times;
  std::map<double, std::vector<double>> commands;
  std::optional<HqParams> hq;
  std::optional<FrfParams> frf;
};

MapRunner::MapRunner(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                     const std::vector<ControllerKind>& controllers) {
  ValidateAxes(cfg, p, axes, "axes");
  RequireThat(!controllers.empty(), "controllers", "no controller given");
  auto s = std::make_shared<State>();
  s->cfg = cfg;
  s->p = p;
  s->axes = axes;
  s->controllers = controllers;
  s->grid.axes = axes;
  const int steps = StepsFor(p.horizon(), cfg.sim.dt);
  s->times = SampleTimes(cfg.sim.dt, steps);
  auto add_command = [&](double a) {
    if (!s->commands.count(a))
      s->commands[a] = StepCommand(p.step_time, a).Sample(cfg.sim.dt, steps);
  };
  add_command(p.step_amplitude);
  for (const MapAxis& a : axes)
    if (a.path == kAmplitude)
      for (double v : a.values) add_command(v);
  // map.criterion: the hq_criteria section and the frf section are read before any run.
  if (p.criterion) {
    s->hq = ReadHqParams(cfg);
    CheckPulseRun(cfg, *s->hq, p);
    if (NeedsChirp(*p.criterion)) s->frf = ReadFrf(cfg);
  }
  s_ = std::move(s);
}

size_t MapRunner::num_cells() const { return s_->grid.num_cells(); }

CellOutcome MapRunner::Run(ControllerKind kind, const MapCell& cell) const {
  const State& s = *s_;
  CellOutcome out = EvaluateOn(s.cfg, s.p, kind, cell, s.commands.at(cell.amplitude), s.times);
  AddCriterion(kind, cell, &out);
  return out;
}

void MapRunner::AddCriterion(ControllerKind kind, const MapCell& cell, CellOutcome* out) const {
  const State& s = *s_;
  if (s.p.criterion && kind != ControllerKind::kDesired) {
    MapParams pulse = s.p;
    pulse.step_amplitude = cell.amplitude;
    const bool chirp = NeedsChirp(*s.p.criterion);
    const HqEvaluation e =
        EvaluateHq(s.cfg, *s.hq, chirp ? *s.frf : FrfParams{}, pulse,
                   ClosedLoop(s.cfg, kind, cell.truth, s.cfg.input.tau), cell.truth, chirp, !chirp);
    out->criterion = OutcomeOf(e, *s.p.criterion);
  }
}

std::vector<CellOutcome> MapRunner::RunCells(size_t controller, size_t k_begin,
                                             size_t k_end) const {
  const State& s = *s_;
  const ControllerKind kind = s.controllers.at(controller);
  std::vector<MapCell> cells;
  std::vector<ClosedLoop> loops;
  for (size_t k = k_begin; k < k_end; ++k) {
    cells.push_back(MakeCell(s.cfg, s.p, s.axes, s.grid.Coordinates(k)));
    loops.push_back(LoopOn(s.cfg, kind, cells.back()));
  }
  std::vector<const ClosedLoop*> lanes;
  std::vector<const std::vector<double>*> commands;
  for (size_t i = 0; i < loops.size(); ++i) {
    lanes.push_back(&loops[i]);
    commands.push_back(&s.commands.at(cells[i].amplitude));
  }
  const std::vector<SimulationResult> runs =
      SimulateBatch(lanes, commands, OptionsFor(s.cfg, Record::kNz));
  std::vector<CellOutcome> out;
  for (size_t i = 0; i < loops.size(); ++i) {
    out.push_back(OutcomeOfRun(s.cfg, s.p, cells[i].amplitude, runs[i], s.times));
    AddCriterion(kind, cells[i], &out.back());
  }
  return out;
}

CellOutcome MapRunner::RunCell(size_t controller, size_t k) const {
  const State& s = *s_;
  return Run(s.controllers.at(controller), MakeCell(s.cfg, s.p, s.axes, s.grid.Coordinates(k)));
}

std::string MapRunner::Task(size_t controller, size_t k) {
  return ByteWriter().Put<uint64_t>(controller).Put<uint64_t>(k).str();
}

std::string MapRunner::RunTask(const std::string& task) const {
  ByteReader r(task);
  const auto c = r.Get<uint64_t>();
  const auto k = r.Get<uint64_t>();
  if (!r.done() || c >= s_->controllers.size() || k >= num_cells())
    throw std::runtime_error("not a task of this map");
  return ToExactJson(RunCell(c, k)).dump();
}

MapResult EvaluateMap(const CaseConfig& cfg, const MapParams& p, const std::vector<MapAxis>& axes,
                      const std::vector<ControllerKind>& controllers, const MapOptions& options) {
  const MapRunner runner(cfg, p, axes, controllers);
  const auto t0 = std::chrono::steady_clock::now();
  MapResult res;
  res.axes = axes;
  res.controllers = controllers;
  res.threads = options.threads;
  const size_t nc = controllers.size();
  const size_t ncell = res.num_cells();
  res.outcomes.assign(nc, std::vector<CellOutcome>(ncell));
  res.nominal.resize(nc);
  res.cell_begin = std::min(options.cell_begin, ncell);
  res.cell_end = std::min(std::max(options.cell_end, res.cell_begin), ncell);
  const size_t nrange = res.cell_end - res.cell_begin;
  // Tasks: every (controller, cell), then the nominal cell per controller, then the desired
  // loop. Each writes only its own slot. Run here, the grid's cells go in chunks of one
  // controller's consecutive cells, each chunk the lanes of the batched kernel (RunCells).
  const size_t grid_tasks = nc * nrange;
  const size_t total = grid_tasks + nc + 1;
  const size_t chunk = static_cast<size_t>(BestBatchWidth());
  const size_t chunks_per_controller = (nrange + chunk - 1) / chunk;
  const MapCell nominal = MakeCell(cfg, p, {}, {});
  std::atomic<size_t> done{0};
  // With `remote`, the grid's runs go there (MPI ranks) and the few others run here.
  const bool remote = static_cast<bool>(options.remote) && grid_tasks > 0;
  // Local task i: grid chunk i (i < nc * chunks_per_controller), then the nominal cells and the
  // desired loop.
  const size_t local_grid = remote ? 0 : nc * chunks_per_controller;
  const size_t local_total = local_grid + nc + 1;
  auto run = [&](size_t local) {
    if (local < local_grid) {
      const size_t c = local / chunks_per_controller;
      const size_t k0 = res.cell_begin + (local % chunks_per_controller) * chunk;
      const size_t k1 = std::min(k0 + chunk, res.cell_end);
      const std::vector<CellOutcome> o = runner.RunCells(c, k0, k1);
      for (size_t k = k0; k < k1; ++k) {
        res.outcomes[c][k] = o[k - k0];
        const size_t d = ++done;
        if (options.progress) options.progress(d, total);
      }
      return;
    }
    const size_t task = grid_tasks + (local - local_grid);
    if (task < grid_tasks + nc) {
      const size_t c = task - grid_tasks;
      res.nominal[c] = runner.Run(controllers[c], nominal);
    } else {
      res.desired = runner.Run(ControllerKind::kDesired, nominal);
    }
    const size_t d = ++done;
    if (options.progress) options.progress(d, total);
  };
  auto parallel = [&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, local_total, 1),
                      [&](const tbb::blocked_range<size_t>& r) {
                        for (size_t i = r.begin(); i != r.end(); ++i) run(i);
                      });
  };
  if (remote) {
    std::vector<std::string> items;
    items.reserve(grid_tasks);
    for (size_t task = 0; task < grid_tasks; ++task)
      items.push_back(MapRunner::Task(task / nrange, res.cell_begin + task % nrange));
    const std::vector<std::string> results = options.remote(items);
    if (results.size() != items.size()) throw std::runtime_error("a remote batch lost results");
    for (size_t task = 0; task < grid_tasks; ++task) {
      const size_t c = task / nrange, k = res.cell_begin + task % nrange;
      res.outcomes[c][k] = CellOutcomeFromExactJson(Json::parse(results[task]), "remote result");
      if (options.progress) options.progress(++done, total);
    }
  }
  if (options.threads == 1) {
    for (size_t i = 0; i < local_total; ++i) run(i);
  } else if (options.threads <= 0) {
    parallel();
  } else {
    // A local arena rather than a process-wide tbb::global_control: the library must not
    // change the parallelism of a caller that runs other work (a tuner, a test).
    tbb::task_arena arena(options.threads);
    arena.execute(parallel);
  }
  res.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

Json ToJson(const CellOutcome& c) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json j{{"status", Name(c.status)},
         {"level", c.level},
         {"overshoot_pct", 100.0 * c.metrics.overshoot},
         {"rise80_s", num(c.metrics.rise80_s)},
         {"settle5_s", num(c.metrics.settle5_s)},
         {"settle1_s", num(c.metrics.settle1_s)},
         {"t_end_s", c.t_end}};
  if (c.criterion) j["criterion"] = ToJson(*c.criterion);
  return j;
}

namespace {

// A ConfigError in RequireThat's form, "path: message".
[[noreturn]] void Bad(const std::string& path, const std::string& message) {
  throw ConfigError(path, path + ": " + message);
}

}  // namespace

ShardRange ShardOf(size_t n, size_t index, size_t count) {
  // 128-bit products: index * n cannot overflow for any size_t n.
  const auto at = [&](size_t i) {
    return static_cast<size_t>(static_cast<unsigned __int128>(i) * n / count);
  };
  return {at(index), at(index + 1)};
}

std::pair<size_t, size_t> ParseShardSpec(const std::string& spec, const std::string& field) {
  const auto fail = [&](const std::string& why) {
    Bad(field, "\"" + spec + "\" is not a shard I/N (" + why + ")");
  };
  const size_t slash = spec.find('/');
  if (slash == std::string::npos) fail("no '/'");
  const auto number = [&](const std::string& text, const char* what) -> size_t {
    if (text.empty() || text.size() > 6 ||
        !std::all_of(text.begin(), text.end(), [](unsigned char ch) { return std::isdigit(ch); }))
      fail(std::string(what) + " must be a whole number of at most 6 digits");
    return std::stoul(text);
  };
  const size_t i = number(spec.substr(0, slash), "I");
  const size_t n = number(spec.substr(slash + 1), "N");
  if (n < 1 || n > 100000) fail("N must be in [1, 100000]");
  if (i >= n) fail("I must be in [0, N - 1]");
  return {i, n};
}

namespace {

Json ExactNumber(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}

double ExactNumberFrom(const Json& j, const std::string& where) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
  }
  Bad(where, "expected a number, \"inf\", \"-inf\" or \"nan\", got " + j.dump());
}

}  // namespace

Json ToExactJson(const CellOutcome& c) {
  Json j{{"status", Name(c.status)},
         {"t_end_s", ExactNumber(c.t_end)},
         {"diverged", c.metrics.diverged},
         {"overshoot", ExactNumber(c.metrics.overshoot)},
         {"rise80_s", ExactNumber(c.metrics.rise80_s)},
         {"settle5_s", ExactNumber(c.metrics.settle5_s)},
         {"settle1_s", ExactNumber(c.metrics.settle1_s)},
         {"level", c.level}};
  if (c.criterion)
    j["criterion"] = {{"name", Name(c.criterion->criterion)},
                      {"value", ExactNumber(c.criterion->value)},
                      {"level", c.criterion->verdict.level},
                      {"defined", c.criterion->verdict.defined},
                      {"reason", c.criterion->verdict.reason}};
  return j;
}

CellOutcome CellOutcomeFromExactJson(const Json& j, const std::string& where) {
  const auto field = [&](const Json& o, const char* key, const std::string& at) -> const Json& {
    if (!o.is_object() || !o.contains(key)) Bad(at + "." + key, "missing");
    return o.at(key);
  };
  const auto integer = [&](const Json& o, const char* key, const std::string& at) {
    const Json& v = field(o, key, at);
    if (!v.is_number_integer()) Bad(at + "." + key, "expected an integer");
    return v.get<int>();
  };
  CellOutcome c;
  const Json& status = field(j, "status", where);
  if (status == "ok")
    c.status = SimStatus::kOk;
  else if (status == "diverged")
    c.status = SimStatus::kDiverged;
  else
    Bad(where + ".status", "expected \"ok\" or \"diverged\"");
  c.t_end = ExactNumberFrom(field(j, "t_end_s", where), where + ".t_end_s");
  const Json& diverged = field(j, "diverged", where);
  if (!diverged.is_boolean()) Bad(where + ".diverged", "expected true or false");
  c.metrics.diverged = diverged.get<bool>();
  c.metrics.overshoot = ExactNumberFrom(field(j, "overshoot", where), where + ".overshoot");
  c.metrics.rise80_s = ExactNumberFrom(field(j, "rise80_s", where), where + ".rise80_s");
  c.metrics.settle5_s = ExactNumberFrom(field(j, "settle5_s", where), where + ".settle5_s");
  c.metrics.settle1_s = ExactNumberFrom(field(j, "settle1_s", where), where + ".settle1_s");
  c.level = integer(j, "level", where);
  if (c.level < 1 || c.level > 4) Bad(where + ".level", "expected 1 to 4");
  if (j.contains("criterion")) {
    const Json& k = j.at("criterion");
    const std::string at = where + ".criterion";
    CriterionOutcome o;
    const Json& name = field(k, "name", at);
    if (!name.is_string()) Bad(at + ".name", "expected a string");
    o.criterion = ParseHqCriterion(name.get<std::string>(), at + ".name");
    o.value = ExactNumberFrom(field(k, "value", at), at + ".value");
    o.verdict.level = integer(k, "level", at);
    o.verdict.defined = integer(k, "defined", at);
    const Json& reason = field(k, "reason", at);
    if (!reason.is_string()) Bad(at + ".reason", "expected a string");
    o.verdict.reason = reason.get<std::string>();
    c.criterion = o;
  }
  return c;
}

}  // namespace adaptune
