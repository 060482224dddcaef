#include "adaptune/src/config.h"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/reference_model.h"

namespace adaptune {
namespace {

std::array<LevelBound, 3> ReadLevels(JsonReader r) {
  std::array<LevelBound, 3> out{};
  for (int i = 0; i < 3; ++i) {
    JsonReader l = r.Object("level" + std::to_string(i + 1));
    out[i].overshoot = l.Positive("overshoot");
    out[i].rise80_s = l.Positive("rise80_s");
    out[i].settle5_s = l.Positive("settle5_s");
    out[i].settle1_s = l.Positive("settle1_s");
    l.Finish();
    if (i > 0) {
      RequireThat(
          out[i].overshoot >= out[i - 1].overshoot && out[i].rise80_s >= out[i - 1].rise80_s &&
              out[i].settle5_s >= out[i - 1].settle5_s && out[i].settle1_s >= out[i - 1].settle1_s,
          l.path(), "each bound must be at least that of the level above");
    }
  }
  r.Finish();
  return out;
}

TimeWindow ReadWindow(JsonReader& r, const std::string& key, double horizon) {
  const std::string path = r.PathOf(key);
  const std::vector<double> v = r.Numbers(key, 2);
  TimeWindow w{v[0], v[1]};
  Require(std::isfinite(w.begin) && w.begin >= 0.0, path + "[0]", w.begin, path + "[0] >= 0");
  Require(std::isfinite(w.end) && w.end > w.begin, path + "[1]", w.end,
          path + "[1] > " + path + "[0] (= " + FormatNumber(w.begin) + ")");
  Require(w.end <= horizon, path + "[1]", w.end,
          path + "[1] <= " + r.PathOf("horizon") + " (= " + FormatNumber(horizon) + ")");
  return w;
}

TdmParams ReadTdm(JsonReader r) {
  TdmParams t;
  RequireThat(!r.Has("window"), r.PathOf("window"),
              "replaced by " + r.PathOf("first_window") + " and " + r.PathOf("last_window") +
                  " (case version 2: [20, 30] and [50, 60] over a 60 s horizon; version 1 was "
                  "[16, 26] and [26, 36] over 36 s)");
  t.horizon = r.Positive("horizon");
  t.first_window = ReadWindow(r, "first_window", t.horizon);
  t.last_window = ReadWindow(r, "last_window", t.horizon);
  Require(t.first_window.end <= t.last_window.begin, r.PathOf("first_window") + "[1]",
          t.first_window.end,
          r.PathOf("first_window") + "[1] <= " + r.PathOf("last_window") +
              "[0] (= " + FormatNumber(t.last_window.begin) + ")");
  t.quiet_g = r.Positive("quiet_g");
  t.scan_step = r.Positive("scan_step");
  t.resolution = r.Positive("resolution");
  Require(t.resolution <= t.scan_step, r.PathOf("resolution"), t.resolution,
          r.PathOf("resolution") + " <= " + r.PathOf("scan_step"));
  t.max_delay = r.Positive("max_delay");
  Require(t.scan_step <= t.max_delay, r.PathOf("scan_step"), t.scan_step,
          r.PathOf("scan_step") + " <= " + r.PathOf("max_delay"));
  Require(t.max_delay / t.scan_step <= 1e6, r.PathOf("scan_step"), t.scan_step,
          r.PathOf("max_delay") + " / " + r.PathOf("scan_step") +
              " <= 1e6 (delays of the scan; raise scan_step or lower max_delay)");
  t.required = r.NonNegative("required");
  t.pitch_break = r.Bool("pitch_break");
  t.hq_grid = r.Positive("hq_grid");
  Require(t.hq_grid <= t.max_delay, r.PathOf("hq_grid"), t.hq_grid,
          r.PathOf("hq_grid") + " <= " + r.PathOf("max_delay"));
  Require(t.max_delay / t.hq_grid <= 1e6, r.PathOf("hq_grid"), t.hq_grid,
          r.PathOf("max_delay") + " / " + r.PathOf("hq_grid") + " <= 1e6 (delays of the grid)");
  r.Finish();
  return t;
}

// A path is key(.key|[index])*: keys of letters, digits, '_', '-' or '$', indices of digits.
// Anything else (an empty key, a leading or trailing dot, "[1x]", "[ 1]") is refused.
std::vector<std::string> SplitPath(const std::string& dotted) {
  const auto bad = [&](const std::string& why) {
    throw ConfigError("--set", "--set: \"" + dotted + "\" is not a path of the form " +
                                   "key(.key|[index])* (" + why + ")");
  };
  const auto key_char = [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '$';
  };
  std::vector<std::string> parts;
  size_t i = 0;
  const size_t n = dotted.size();
  if (n == 0) bad("empty");
  bool need_key = true;
  while (i < n) {
    if (need_key) {
      const size_t b = i;
      while (i < n && key_char(dotted[i])) ++i;
      if (i == b) bad("empty key at character " + std::to_string(b + 1));
      parts.push_back(dotted.substr(b, i - b));
      need_key = false;
    } else if (dotted[i] == '.') {
      ++i;
      need_key = true;
      if (i == n) bad("trailing '.'");
    } else if (dotted[i] == '[') {
      const size_t b = ++i;
      while (i < n && std::isdigit(static_cast<unsigned char>(dotted[i]))) ++i;
      if (i == b || i >= n || dotted[i] != ']' || i - b > 9)
        bad("an index is [digits], at most 9 of them");
      parts.push_back("[" + dotted.substr(b, i - b));
      ++i;
    } else {
      bad("unexpected '" + std::string(1, dotted[i]) + "' at character " + std::to_string(i + 1));
    }
  }
  return parts;
}

Json* Resolve(Json* j, const std::string& dotted) {
  Json* node = j;
  std::string walked;
  for (const auto& part : SplitPath(dotted)) {
    if (part[0] == '[') {
      const size_t idx = std::stoul(part.substr(1));  // 1 to 9 digits (SplitPath)
      walked += "[" + part.substr(1) + "]";
      RequireThat(node->is_array() && idx < node->size(), walked, "no such array element");
      node = &(*node)[idx];
    } else {
      walked += (walked.empty() ? "" : ".") + part;
      RequireThat(node->is_object() && node->contains(part), walked, "unknown key");
      node = &(*node)[part];
    }
  }
  return node;
}

}  // namespace

void SetPath(Json* j, const std::string& dotted, const Json& value) {
  RequireThat(!dotted.empty(), "--set", "empty path");
  *Resolve(j, dotted) = value;
}

const Json& GetPath(const Json& j, const std::string& dotted) {
  return *Resolve(const_cast<Json*>(&j), dotted);
}

void ApplyOverride(Json* j, const std::string& assignment) {
  const auto eq = assignment.find('=');
  RequireThat(eq != std::string::npos && eq > 0, "--set",
              "\"" + assignment + "\" is not of the form PATH=JSON");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  const std::string where = "--set " + path;
  RequireThat(IsValidUtf8(text), where, "the value is not valid UTF-8");
  // " 5" once read as the number 5 and "5 " as the string "5 ": neither is meant.
  RequireThat(text.empty() || (text.find_first_of(" \t\r\n") != 0 &&
                               text.find_last_of(" \t\r\n") != text.size() - 1),
              where, "the value \"" + text + "\" has a space before or after it");
  // An array, object, quoted string, keyword or number is JSON and must parse (strictly: 1e400,
  // a duplicate key and malformed text are errors); anything else is a string
  // (--set l1.form=predictor, --set report.profiles.quick.strip=0:0.6:301).
  const size_t first = text.find_first_not_of(" \t");
  const char c0 = first == std::string::npos ? '\0' : text[first];
  char* end = nullptr;
  std::strtod(text.c_str(), &end);
  const bool number = !text.empty() && end == text.c_str() + text.size() &&
                      text.find_first_of("iInN") == std::string::npos;
  const bool json = c0 == '[' || c0 == '{' || c0 == '"' || number || text == "true" ||
                    text == "false" || text == "null";
  const Json value = json ? ParseJsonStrict(text, where, where) : Json(text);
  // The last key may be new in an existing object, so that an optional key (sim.max_steps,
  // report.profiles.quick.strip) can be given; the section's reader refuses a misspelt one.
  const std::vector<std::string> parts = SplitPath(path);
  if (parts.back()[0] != '[') {
    const size_t dot = path.rfind('.');
    Json* parent = dot == std::string::npos ? j : Resolve(j, path.substr(0, dot));
    if (parent->is_object() && !parent->contains(parts.back())) {
      (*parent)[parts.back()] = value;
      return;
    }
  }
  SetPath(j, path, value);
}

Json ReadJsonFile(const std::string& path) {
  return ParseJsonStrict(ReadInputFile(path, path), path, path);
}

void SimParams::CheckHorizon(double horizon, const std::string& field) const {
  // Runs call this before they start: the messages are built only when a rule fails.
  if (!(std::isfinite(horizon) && horizon > 0))
    Require(false, field, horizon, field + " > 0 and finite");
  if (!(horizon >= 10 * dt))
    Require(false, field, horizon, field + " >= 10 sim.dt (= " + FormatNumber(10 * dt) + " s)");
  const double steps = horizon / dt;
  if (!(steps <= static_cast<double>(max_steps)))
    throw ConfigError(field, field + " = " + FormatNumber(horizon) + " s is " +
                                 FormatNumber(std::round(steps)) +
                                 " steps of sim.dt = " + FormatNumber(dt) +
                                 " s, above the cap sim.max_steps = " + std::to_string(max_steps) +
                                 " (raise it with --set sim.max_steps=N if the memory allows: "
                                 "about 150 bytes per recorded step)");
}

CaseConfig ParseConfig(const Json& j) {
  CaseConfig c;
  JsonReader r(j, "");
  if (r.Has("$comment")) r.Raw("$comment");
  c.plant = ReadPlant(r.Object("plant"));
  {
    JsonReader d = r.Object("design");
    c.design = ReadCoefficients(d);
    d.Finish();
  }
  c.input = ReadInputChannel(r.Object("input"));
  c.baseline = ReadBaseline(r.Object("baseline"));
  {
    JsonReader ref = r.Object("reference");
    c.Q0 = ref.Matrix3("Q0");
    ref.Finish();
  }
  // Every registered controller's own section (mrac, l1, ...).
  for (const ControllerInfo& info : Controllers())
    c.controllers.push_back(info.section.empty() ? std::any() : info.read(r.Object(info.section)));
  c.projection = ReadProjection(r.Object("projection"));
  {
    JsonReader s = r.Object("sim");
    c.sim.dt = s.Positive("dt");
    if (s.Has("max_steps")) {
      c.sim.max_steps = s.Integer("max_steps");
      Require(c.sim.max_steps >= 10, s.PathOf("max_steps"), c.sim.max_steps,
              s.PathOf("max_steps") + " >= 10");
    }
    c.sim.horizon = s.Positive("horizon");
    c.sim.CheckHorizon(c.sim.horizon, s.PathOf("horizon"));
    c.sim.divergence_nz = s.Positive("divergence_nz");
    s.Finish();
  }
  c.command = ReadCommand(r.Object("command"));
  c.chirp = ReadChirp(r.Object("chirp"));
  {
    JsonReader k = r.Object("cost");
    c.cost.w_inf = k.NonNegative("w_inf");
    c.cost.w_2 = k.NonNegative("w_2");
    c.cost.w_u = k.NonNegative("w_u");
    c.cost.diverged_penalty = k.Positive("diverged_penalty");
    k.Finish();
  }
  c.levels = ReadLevels(r.Object("levels"));
  c.tdm = ReadTdm(r.Object("tdm"));
  c.sim.CheckHorizon(c.tdm.horizon, "tdm.horizon");
  {
    JsonReader e = r.Object("equivalence");
    c.equivalence.gamma = e.Vector3("gamma");
    for (int i = 0; i < 3; ++i)
      Require(c.equivalence.gamma[i] > 0, e.PathOf("gamma") + "[" + std::to_string(i) + "]",
              c.equivalence.gamma[i], e.PathOf("gamma") + "[" + std::to_string(i) + "] > 0");
    c.equivalence.gamma_lambda_forms = e.Positive("gamma_lambda_forms");
    c.equivalence.gamma_lambda_unknown = e.Positive("gamma_lambda_unknown");
    c.equivalence.plant_lambda = e.Positive("plant_lambda");
    Require(c.equivalence.plant_lambda != 1.0, e.PathOf("plant_lambda"), c.equivalence.plant_lambda,
            e.PathOf("plant_lambda") + " != 1 (check 8.3 needs an unknown effectiveness)");
    e.Finish();
  }
  for (const char* section : {"tuner", "map", "frf", "report"}) {
    const Json& s = r.Raw(section);
    RequireThat(s.is_object(), section, "expected an object");
  }
  c.tuner = j.at("tuner");
  c.map = j.at("map");
  c.frf = j.at("frf");
  c.report = j.at("report");
  // Optional sections, so that configs (and checkpoints) written before them still parse; the
  // subcommands that need them read them strictly: `pareto` (tuner/pareto.cc), `hq_criteria`
  // (`hq` and map.criterion, ReadHqParams), `montecarlo` (`montecarlo` and `worstcase`,
  // ReadMonteCarloParams).
  for (auto [key, into] : {std::pair{"pareto", &c.pareto}, std::pair{"hq_criteria", &c.hq_criteria},
                           std::pair{"montecarlo", &c.montecarlo}}) {
    if (!r.Has(key)) continue;
    const Json& s = r.Raw(key);
    RequireThat(s.is_object(), key, "expected an object");
    *into = s;
  }
  r.Finish();
  // Cross-section checks: the reference model must exist for this design and Q0.
  ReferenceModel::Build(c.design, c.plant.V / c.plant.g, c.baseline, c.Q0);
  c.resolved = j;
  return c;
}

CaseConfig LoadConfig(const std::string& path, const std::vector<std::string>& overrides) {
  Json j = ReadJsonFile(path);
  for (const auto& o : overrides) ApplyOverride(&j, o);
  return ParseConfig(j);
}

Json ToJson(const CaseConfig& c) { return c.resolved; }

}  // namespace adaptune
