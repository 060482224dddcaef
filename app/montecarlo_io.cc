#include "app/montecarlo_io.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "adaptune/version.h"
#include "report/output.h"

namespace adaptune::cli {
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
  std::string s = "adaptune simulate --config " + run.config_path + " --controller " + controller +
                  " --command " + point.command + " --horizon " + FormatNumber(run.map.horizon());
  for (const auto& o : point.overrides) s += " --set " + o;
  return s + " --out <dir>";
}

std::string SampleCommand(const MonteCarloRun& run, std::uint64_t k) {
  return "adaptune montecarlo --config " + run.config_path + " --seed " + std::to_string(run.seed) +
         " --samples " + std::to_string(run.samples) + " --only " + std::to_string(k) +
         " --controllers " + ControllerList(run.controllers) +
         (run.mc.tuning_command ? " --tuning-command" : "") + " --out <dir>";
}

std::string SamplesCsv(const MonteCarloRun& run, const std::vector<DispersedResult>& rows) {
  std::ostringstream csv;
  csv << "sample";
  for (const auto& p : run.mc.parameters) csv << ',' << p.path;
  for (auto k : run.controllers) {
    const std::string n = Name(k);
    csv << ',' << n << ".overshoot," << n << ".rise80_s," << n << ".settle5_s," << n
        << ".settle1_s," << n << ".level," << n << ".status";
    if (run.mc.tuning_command) csv << ',' << n << ".J";
  }
  csv << ",status,error,rerun\n";
  for (const DispersedResult& r : rows) {
    csv << r.index;
    for (double v : r.point.values) csv << ',' << FormatNumber(v);
    for (size_t c = 0; c < run.controllers.size(); ++c) {
      if (!r.ok()) {
        csv << ",,,,,,";
        if (run.mc.tuning_command) csv << ',';
        continue;
      }
      const DispersedOutcome& o = r.outcomes[c];
      const StepMetrics& m = o.step.metrics;
      csv << ',' << Csv(m.overshoot) << ',' << Csv(m.rise80_s) << ',' << Csv(m.settle5_s) << ','
          << Csv(m.settle1_s) << ',' << o.step.level << ',' << Name(o.step.status);
      if (run.mc.tuning_command) csv << ',' << Csv(*o.J);
    }
    csv << ',' << (r.ok() ? "ok" : "inadmissible") << ',' << CsvField(r.point.error) << ','
        << CsvField(SimulateCommand(run, r.point, "<controller>")) << '\n';
  }
  return csv.str();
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
              {"rerun", SampleCommand(run, 0)},
              {"provenance", Provenance(run.cfg)}};
}

}  // namespace adaptune::cli
