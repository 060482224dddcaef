#include "src/config.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "src/controllers/registry.h"
#include "src/reference_model.h"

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

std::vector<std::string> SplitPath(const std::string& dotted) {
  std::vector<std::string> parts;
  std::string cur;
  for (char ch : dotted) {
    if (ch == '.' || ch == '[') {
      if (!cur.empty()) parts.push_back(cur);
      cur.clear();
    } else if (ch == ']') {
      parts.push_back("[" + cur);
      cur.clear();
    } else {
      cur += ch;
    }
  }
  if (!cur.empty()) parts.push_back(cur);
  return parts;
}

Json* Resolve(Json* j, const std::string& dotted) {
  Json* node = j;
  std::string walked;
  for (const auto& part : SplitPath(dotted)) {
    if (part[0] == '[') {
      size_t idx = 0;
      try {
        idx = std::stoul(part.substr(1));
      } catch (const std::logic_error&) {
        throw ConfigError(dotted, dotted + ": bad array index");
      }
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
  Json value = Json::parse(text, nullptr, false);
  if (value.is_discarded()) value = text;
  SetPath(j, path, value);
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  RequireThat(in.good(), path, "cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return Json::parse(ss.str());
  } catch (const Json::parse_error& e) {
    throw ConfigError(path, path + ": malformed JSON: " + e.what());
  }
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
    c.sim.horizon = s.Positive("horizon");
    Require(c.sim.horizon >= 10 * c.sim.dt, s.PathOf("horizon"), c.sim.horizon,
            s.PathOf("horizon") + " >= 10 dt");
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
