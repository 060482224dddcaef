#include "adaptune/report/montecarlo_io.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "adaptune/report/output.h"
#include "adaptune/version.h"

namespace adaptune {
namespace {

// A CSV field: quoted (quotes doubled) when it holds a comma, a quote or a line break.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

Json Num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string ControllerList(const std::vector<ControllerKind>& ks) {
  std::string s;
  for (auto k : ks) s += (s.empty() ? "" : ",") + std::string(Name(k));
  return s;
}

}  // namespace

std::vector<double> NominalValues(const CaseConfig& cfg, const MapParams& map,
                                  const MonteCarloParams& mc) {
  std::vector<double> v;
  for (const auto& p : mc.parameters)
    v.push_back(p.path == "plant.pitch_break" ? (map.pitch_break ? 1.0 : 0.0)
                                              : GetPath(cfg.resolved, p.path).get<double>());
  return v;
}

std::string SimulateCommand(const MonteCarloRun& run, const DispersedPoint& point,
                            const std::string& controller) {
  std::string s = "adaptune simulate --config " + ShellQuote(run.config_path) + " --controller " +
                  controller + " --command " + ShellQuote(point.command) + " --horizon " +
                  FormatNumber(run.map.horizon());
  for (const auto& o : point.overrides) s += " --set " + ShellQuote(o);
  return s + " --out <dir>";
}

std::string SampleCommand(const MonteCarloRun& run, std::uint64_t k) {
  return "adaptune montecarlo --config " + ShellQuote(run.config_path) + " --seed " +
         std::to_string(run.seed) + " --samples " + std::to_string(run.samples) + " --only " +
         std::to_string(k) + " --controllers " + ControllerList(run.controllers) +
         (run.mc.tuning_command ? " --tuning-command" : "") + " --out <dir>";
}

std::string SamplesCsv(const MonteCarloRun& run, const std::vector<DispersedResult>& rows) {
  std::ostringstream csv;
  csv << "sample";
  for (const auto& p : run.mc.parameters) csv << ',' << p.path;
  for (auto k : run.controllers) {
    const std::string n = Name(k);
    csv << ',' << n << ".overshoot," << n << ".rise80_s," << n << ".settle5_s," << n
        << ".settle1_s," << n << ".level," << n << ".status," << n << ".t_end_s";
    if (run.mc.tuning_command) csv << ',' << n << ".J";
  }
  csv << ",status,error,rerun\n";
  for (const DispersedResult& r : rows) {
    csv << r.index;
    for (double v : r.point.values) csv << ',' << FormatNumber(v);
    for (size_t c = 0; c < run.controllers.size(); ++c) {
      if (!r.ok()) {
        csv << ",,,,,,,";
        if (run.mc.tuning_command) csv << ',';
        continue;
      }
      const DispersedOutcome& o = r.outcomes[c];
      const StepMetrics& m = o.step.metrics;
      // Exact (FormatNumber): the rows read back bit for bit (ParseSamplesCsv).
      csv << ',' << FormatNumber(m.overshoot) << ',' << FormatNumber(m.rise80_s) << ','
          << FormatNumber(m.settle5_s) << ',' << FormatNumber(m.settle1_s) << ',' << o.step.level
          << ',' << Name(o.step.status) << ',' << FormatNumber(o.step.t_end);
      if (run.mc.tuning_command) csv << ',' << FormatNumber(*o.J);
    }
    csv << ',' << (r.ok() ? "ok" : "inadmissible") << ',' << CsvField(r.point.error) << ','
        << CsvField(SimulateCommand(run, r.point, "<controller>")) << '\n';
  }
  return csv.str();
}

namespace {

// The fields of one CSV line (RFC 4180 quoting: "..." with "" for a quote).
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        f.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        f.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      f.emplace_back();
    } else {
      f.back() += ch;
    }
  }
  return f;
}

double ParseExact(const std::string& s, const std::string& where) {
  if (s == "inf") return INFINITY;
  if (s == "-inf") return -INFINITY;
  if (s == "nan") return std::numeric_limits<double>::quiet_NaN();  // FormatNumber's NaN
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw ConfigError(where, where + ": \"" + s + "\" is not a number");
  return v;
}

}  // namespace

std::vector<DispersedResult> ParseSamplesCsv(const MonteCarloRun& run, const std::string& text,
                                             const std::string& field) {
  std::istringstream in(text);
  std::string line;
  RequireThat(static_cast<bool>(std::getline(in, line)), field, "empty file, no header");
  const std::string header = SamplesCsv(run, {});
  RequireThat(line + "\n" == header, field,
              "the header does not match this run's parameters and controllers: expected \"" +
                  header.substr(0, header.size() - 1) + "\"");
  const size_t per = run.mc.tuning_command ? 8 : 7;
  const size_t np = run.mc.parameters.size(), nc = run.controllers.size();
  const size_t width = 1 + np + per * nc + 3;
  std::vector<DispersedResult> rows;
  for (size_t n = 2; std::getline(in, line); ++n) {
    const std::string where = field + " line " + std::to_string(n);
    const std::vector<std::string> f = SplitCsvLine(line);
    RequireThat(f.size() == width, where,
                std::to_string(f.size()) + " fields, expected " + std::to_string(width));
    DispersedResult r;
    const double k = ParseExact(f[0], where);
    RequireThat(k >= 0 && k == std::floor(k) && k < 1.8e19, where, "bad sample index " + f[0]);
    r.index = static_cast<std::uint64_t>(k);
    std::vector<double> values(np);
    for (size_t j = 0; j < np; ++j) values[j] = ParseExact(f[1 + j], where);
    r.point = MakePoint(run.cfg, run.map, run.mc, values);
    const std::string& status = f[1 + np + per * nc];
    RequireThat(status == "ok" || status == "inadmissible", where, "bad status " + status);
    if (status == "inadmissible") {
      r.point.error = f[2 + np + per * nc];
      RequireThat(!r.point.error.empty(), where, "an inadmissible sample without its error");
    } else {
      for (size_t c = 0; c < nc; ++c) {
        const size_t b = 1 + np + per * c;
        DispersedOutcome o;
        StepMetrics& m = o.step.metrics;
        m.overshoot = ParseExact(f[b], where);
        m.rise80_s = ParseExact(f[b + 1], where);
        m.settle5_s = ParseExact(f[b + 2], where);
        m.settle1_s = ParseExact(f[b + 3], where);
        const double level = ParseExact(f[b + 4], where);
        RequireThat(level == 1 || level == 2 || level == 3 || level == 4, where,
                    "bad level " + f[b + 4]);
        o.step.level = static_cast<int>(level);
        RequireThat(f[b + 5] == "ok" || f[b + 5] == "diverged", where, "bad status " + f[b + 5]);
        o.step.status = f[b + 5] == "ok" ? SimStatus::kOk : SimStatus::kDiverged;
        m.diverged = o.step.status == SimStatus::kDiverged;
        o.step.t_end = ParseExact(f[b + 6], where);
        if (run.mc.tuning_command) o.J = ParseExact(f[b + 7], where);
        r.outcomes.push_back(o);
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

Json LevelsJson(const LevelStatistics& s) {
  Json j = Json::object();
  static const char* keys[4] = {"level_1", "level_2", "level_3", "worse"};
  for (int l = 0; l < 4; ++l) {
    const auto [lo, hi] = s.Interval(l);
    j[keys[l]] = {{"count", s.counts[l]}, {"fraction", s.Fraction(l)}, {"ci95", {lo, hi}}};
  }
  return j;
}

Json WorstSamples(const MonteCarloRun& run, const std::vector<DispersedResult>& rows, size_t c,
                  Objective objective, int n) {
  std::vector<std::pair<double, size_t>> order;
  for (size_t i = 0; i < rows.size(); ++i)
    if (rows[i].ok()) order.push_back({ObjectiveValue(objective, rows[i].outcomes[c], run.map), i});
  std::stable_sort(order.begin(), order.end(), [&](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : rows[a.second].index < rows[b.second].index;
  });
  if (order.size() > static_cast<size_t>(n)) order.resize(n);
  Json out = Json::array();
  for (const auto& [value, i] : order) {
    const DispersedResult& r = rows[i];
    const DispersedOutcome& o = r.outcomes[c];
    Json values = Json::object();
    for (size_t j = 0; j < run.mc.parameters.size(); ++j)
      values[run.mc.parameters[j].path] = r.point.values[j];
    Json w{{"sample", r.index},
           {"value", value},
           {"level", o.step.level},
           {"status", Name(o.step.status)},
           {"outcome", ToJson(o.step)},
           {"values", values},
           {"set", r.point.overrides},
           {"rerun", SimulateCommand(run, r.point, Name(run.controllers[c]))},
           {"rerun_sample", SampleCommand(run, r.index)}};
    if (o.J) w["J"] = *o.J;
    out.push_back(w);
  }
  return out;
}

Json SummaryJson(const MonteCarloRun& run, const std::vector<DispersedResult>& rows) {
  Json per = Json::object();
  for (size_t c = 0; c < run.controllers.size(); ++c) {
    const LevelStatistics s = CountLevels(rows, c);
    const std::vector<double> rho = OvershootRankCorrelations(rows, c);
    Json jr = Json::object();
    for (size_t j = 0; j < rho.size(); ++j) jr[run.mc.parameters[j].path] = rho[j];
    Json worst{
        {"overshoot", WorstSamples(run, rows, c, Objective::kOvershoot, run.mc.worst_samples)},
        {"settle1", WorstSamples(run, rows, c, Objective::kSettle1, run.mc.worst_samples)}};
    if (run.mc.tuning_command)
      worst["J"] = WorstSamples(run, rows, c, Objective::kJ, run.mc.worst_samples);
    per[Name(run.controllers[c])] = {{"levels", LevelsJson(s)},
                                     {"samples", s.samples},
                                     {"diverged", s.diverged},
                                     {"rank_correlation_overshoot", jr},
                                     {"worst", worst}};
  }
  Json bad = Json::array();
  for (const DispersedResult& r : rows)
    if (!r.ok()) bad.push_back({{"sample", r.index}, {"error", r.point.error}});
  Json nominal = Json::object();
  const std::vector<double> nom = NominalValues(run.cfg, run.map, run.mc);
  for (size_t j = 0; j < nom.size(); ++j) nominal[run.mc.parameters[j].path] = Num(nom[j]);
  Json cnames = Json::array();
  for (auto k : run.controllers) cnames.push_back(Name(k));
  return Json{{"format", kMonteCarloFormat},
              {"version", kVersion},
              {"seed", run.seed},
              {"samples", run.samples},
              {"evaluated", rows.size()},
              {"controllers_order", cnames},
              {"montecarlo", ToJson(run.mc)},
              {"nominal", nominal},
              {"scenario",
               {{"step_time_s", run.map.step_time},
                {"step_amplitude_g", run.map.step_amplitude},
                {"horizon_s", run.map.horizon()},
                {"pitch_break", run.map.pitch_break},
                {"dt_s", run.cfg.sim.dt},
                {"tuning_command", run.mc.tuning_command}}},
              {"sampling",
               "sample k, parameter j: u = SplitMix64 mix of (seed, k, j) in (0, 1), value = "
               "the distribution's inverse CDF at u (docs/model.md section 20)"},
              {"levels_note",
               "fractions of the admissible samples; 95 % Clopper-Pearson intervals; level 4 "
               "(worse) includes diverged runs"},
              {"controllers", per},
              {"inadmissible", bad},
              {"rerun_sample",
               [&] {
                 // The command of sample <k> (each worst sample carries its own).
                 std::string c = SampleCommand(run, 0);
                 return c.replace(c.find(" --only 0") + 8, 1, "<k>");
               }()},
              {"provenance", Provenance(run.cfg)}};
}

}  // namespace adaptune
