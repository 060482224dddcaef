// adaptune worstcase: where in the uncertainty box of montecarlo.parameters is one controller's
// worst case? A global search (GA or ISRES, then COBYLA) maximising one objective, against the
// worst cell of a grid over the same box and the worst of the Monte Carlo samples.
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <optional>
#include <sstream>

#include "adaptune/report/montecarlo_io.h"
#include "adaptune/tuner/worst_case.h"
#include "adaptune/version.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct WorstCaseCliOptions {
  CaseOptions c;
  std::string controller;
  std::string objective = "overshoot";
  std::optional<std::string> algorithm;  // not given: montecarlo.worst_case.algorithm
  std::optional<long> samples;           // the Monte Carlo reference; not given: montecarlo.samples
  std::optional<std::uint64_t> seed;     // its seed; not given: montecarlo.seed
  std::optional<int> grid_points;        // not given: montecarlo.worst_case.grid_points
  int threads = 0;
  std::string out;
  CommonFlags f;
};

// A point with its outcome, objective and rerun command.
Json PointJson(const MonteCarloRun& run, const DispersedResult& r, Objective obj) {
  const DispersedOutcome& o = r.outcomes.front();
  Json values = Json::object();
  for (size_t j = 0; j < run.mc.parameters.size(); ++j)
    values[run.mc.parameters[j].path] = r.point.values[j];
  Json j{{"objective", ObjectiveValue(obj, o, run.map)},
         {"values", values},
         {"outcome", ToJson(o.step)},
         {"set", r.point.overrides},
         {"rerun", SimulateCommand(run, r.point, Name(run.controllers.front()))}};
  if (o.J) j["J"] = *o.J;
  return j;
}

// The admissible row with the largest objective (ties: the first), or -1.
int WorstRow(const std::vector<DispersedResult>& rows, Objective obj, const MapParams& map) {
  int best = -1;
  double v = -INFINITY;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].ok()) continue;
    const double x = ObjectiveValue(obj, rows[i].outcomes.front(), map);
    if (best < 0 || x > v) {
      best = static_cast<int>(i);
      v = x;
    }
  }
  return best;
}

std::string Brief(const MonteCarloParams& mc, const DispersedResult& r) {
  std::ostringstream os;
  for (size_t j = 0; j < mc.parameters.size(); ++j)
    os << (j ? " " : "") << mc.parameters[j].path << "=" << Sig(r.point.values[j], 6);
  return os.str();
}

// The objective for people: a diverged run (1e6 (2 - t_end / horizon)) by the time it ended.
std::string ObjectiveText(Objective o, double v, double horizon) {
  std::ostringstream os;
  // J carries the cost section's own penalty over the tuning horizon: printed as it is.
  if (o == Objective::kJ) return Sig(v, 6);
  if (v >= 1e6) return "diverged at " + Sig((2.0 - v / 1e6) * horizon, 4) + " s";
  if (o == Objective::kOvershoot) {
    os << std::fixed << std::setprecision(2) << 100.0 * v << " %";
  } else if (o == Objective::kSettle1) {
    os << Sig(v, 6) << " s";
  } else {
    os << Sig(v, 6);
  }
  return os.str();
}

int Run(const WorstCaseCliOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const MapParams map = ReadMapParams(cfg);
  MonteCarloParams mc = ReadMonteCarloParams(cfg);
  tuner::WorstCaseOptions wo = tuner::ReadWorstCaseOptions(mc);
  const ControllerKind kind = ParseControllerList(o.controller, "--controller").at(0);
  RequireThat(o.controller.find(',') == std::string::npos, "--controller",
              "one controller (the search is per controller)");
  const Objective objective = ParseObjective(o.objective, "--objective");
  if (objective == Objective::kJ) mc.tuning_command = true;
  if (o.algorithm) {
    RequireThat(*o.algorithm == "ga" || *o.algorithm == "isres", "--algorithm",
                "\"" + *o.algorithm + "\" violates --algorithm in {ga, isres}");
    wo.algorithm = *o.algorithm;
  }
  if (o.grid_points) wo.grid_points = *o.grid_points;
  Require(wo.grid_points == 0 || wo.grid_points >= 2, "--grid-points", wo.grid_points,
          "--grid-points = 0 (no grid) or >= 2");
  const long samples = o.samples.value_or(mc.samples);
  Require(samples >= 0 && samples <= mc.max_samples, "--samples", static_cast<double>(samples),
          "0 <= --samples <= montecarlo.max_samples = " + std::to_string(mc.max_samples));
  const std::uint64_t seed = o.seed.value_or(mc.seed);
  const std::vector<std::vector<double>> grid =
      wo.grid_points > 0 ? tuner::BoxGrid(mc, wo.grid_points, wo.max_grid_cells, "--grid-points")
                         : std::vector<std::vector<double>>{};
  OutputDir out(o.out);
  const int threads = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();

  // The search.
  if (!o.f.quiet)
    std::cerr << "worstcase: " << Name(kind) << ", maximise " << Name(objective) << " over "
              << mc.parameters.size() << " parameters (" << wo.algorithm << " + COBYLA)\n";
  const tuner::WorstCaseResult w = tuner::SearchWorstCase(
      cfg, map, mc, kind, objective, wo, o.threads, [&](const tuner::GenerationLog& g) {
        if (!o.f.quiet)
          std::cerr << "worstcase: generation " << g.generation << ", " << g.evaluations
                    << " evaluations, worst " << Name(objective) << " so far "
                    << ObjectiveText(objective, -g.best.f.J, map.horizon()) << "\n";
      });

  // The references: the grid over the same box, the Monte Carlo samples.
  MonteCarloOptions mo;
  mo.threads = o.threads;
  ProgressPrinter grid_printer("worstcase grid", o.f.quiet);
  mo.progress = [&grid_printer](size_t d, size_t t) { grid_printer(d, t); };
  const auto tg = std::chrono::steady_clock::now();
  const std::vector<DispersedResult> grid_rows = EvaluatePoints(cfg, map, mc, {kind}, grid, mo);
  const double grid_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - tg).count();
  ProgressPrinter mc_printer("worstcase montecarlo", o.f.quiet);
  mo.progress = [&mc_printer](size_t d, size_t t) { mc_printer(d, t); };
  std::vector<std::uint64_t> indices(samples);
  std::iota(indices.begin(), indices.end(), std::uint64_t{0});
  const auto tm = std::chrono::steady_clock::now();
  const std::vector<DispersedResult> mc_rows =
      EvaluateSamples(cfg, map, mc, {kind}, seed, indices, mo);
  const double mc_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - tm).count();

  out.Create();
  out.WriteJson("config.json", cfg.resolved);
  const MonteCarloRun run{cfg, map, mc, {kind}, seed, samples, out.Path("config.json")};
  const int gi = WorstRow(grid_rows, objective, map);
  const int mi = WorstRow(mc_rows, objective, map);

  std::ostringstream log;
  log << "generation,evaluations,worst_" << Name(objective) << "\n";
  for (const auto& g : w.log)
    log << g.generation << ',' << g.evaluations << ',' << Csv(-g.best.f.J) << '\n';
  out.WriteText("search.csv", log.str());

  Json box = Json::array();
  for (const auto& p : mc.parameters) {
    const auto [lo, hi] = p.Box(mc.box_sigmas);
    box.push_back({{"path", p.path},
                   {"distribution", p.Describe()},
                   {"lower", lo},
                   {"upper", hi},
                   {"scale", p.distribution == Distribution::kLogUniform ? "log" : "linear"}});
  }
  Json jgrid = {{"points_per_parameter", wo.grid_points}, {"cells", grid_rows.size()}};
  if (gi >= 0) jgrid["worst"] = PointJson(run, grid_rows[gi], objective);
  Json jmc = {{"samples", samples}, {"seed", seed}};
  if (mi >= 0) {
    jmc["worst"] = PointJson(run, mc_rows[mi], objective);
    jmc["worst"]["sample"] = mc_rows[mi].index;
    jmc["worst"]["rerun_sample"] = SampleCommand(run, mc_rows[mi].index);
  }
  Json cmp = Json::object();
  if (gi >= 0) {
    const double g = ObjectiveValue(objective, grid_rows[gi].outcomes.front(), map);
    cmp["grid"] = {{"objective", g},
                   {"search_minus_grid", w.objective - g},
                   {"search_at_least_grid", w.objective >= g}};
  }
  if (mi >= 0) {
    const double m = ObjectiveValue(objective, mc_rows[mi].outcomes.front(), map);
    cmp["montecarlo"] = {{"objective", m},
                         {"search_minus_montecarlo", w.objective - m},
                         {"search_at_least_montecarlo", w.objective >= m}};
  }

  std::vector<std::string> figures;
  if (!w.log.empty() && WillPlot(o.f.plot, "worstcase")) {
    std::ostringstream g;
    const double scale = objective == Objective::kOvershoot ? 100.0 : 1.0;
    const std::string unit = objective == Objective::kOvershoot ? " (%)"
                             : objective == Objective::kSettle1 ? " (s)"
                                                                : "";
    g << std::setprecision(17)
      << "reset\nset encoding utf8\nset termoption noenhanced\n$log << EOD\n";
    for (const auto& e : w.log) g << e.evaluations << ' ' << scale * -e.best.f.J << '\n';
    g << "EOD\nset title "
      << GnuplotString(std::string("Worst-case search, ") + Name(kind) + ": the largest " +
                       Name(objective) + " found against the grid's and the samples' worst")
      << "\nset xlabel 'evaluations'\nset ylabel "
      << GnuplotString(std::string(Name(objective)) + unit)
      << "\nset key bottom right box opaque\nset grid\nset tics out\nplot $log using 1:2 with "
         "steps lw 2 lc rgb 'black' title 'search ("
      << wo.algorithm << " + COBYLA)'";
    if (gi >= 0)
      g << ", " << scale * cmp["grid"]["objective"].get<double>()
        << " with lines dt 2 lw 2 lc rgb '#1f77b4' title "
        << GnuplotString("worst of the " + std::to_string(grid_rows.size()) + "-cell grid");
    if (mi >= 0)
      g << ", " << scale * cmp["montecarlo"]["objective"].get<double>()
        << " with lines dt 3 lw 2 lc rgb '#d62728' title "
        << GnuplotString("worst of " + std::to_string(samples) + " Monte Carlo samples");
    g << "\n";
    figures = DrawPngAndSvg(out, {{"search", g.str()}}, "1000,700");
  }

  Json res{{"format", formats::kWorstCase},
           {"version", kVersion},
           {"controller", Name(kind)},
           {"objective", Name(objective)},
           {"objective_note",
            "maximised; overshoot as a fraction, settle1 in s (never settled: 2 x "
            "map.after_step), J the tuning command's cost; a diverged run counts "
            "1e6 (2 - t_end / horizon)"},
           {"box", box},
           {"box_sigmas", mc.box_sigmas},
           {"search",
            {{"options", tuner::ToJson(wo)},
             {"evaluations", w.evaluations},
             {"stop_reason", w.stop_reason}}},
           {"worst", PointJson(run, w.worst, objective)},
           {"grid", jgrid},
           {"montecarlo", jmc},
           {"comparison", cmp},
           {"files", {{"search_log", "search.csv"}, {"figures", figures}}},
           {"provenance", Provenance(cfg)},
           {"timing",
            {{"search_s", w.elapsed_s},
             {"grid_s", grid_s},
             {"montecarlo_s", mc_s},
             {"threads", threads}}}};
  StampResult(&res, formats::kWorstCase, w.elapsed_s + grid_s + mc_s);
  out.WriteJson("worstcase.json", res);

  std::ostringstream s;
  s << "worstcase: " << Name(kind) << ", largest " << Name(objective) << " over the box of "
    << mc.parameters.size() << " parameters\n";
  s << "  search (" << wo.algorithm << " + COBYLA, " << w.evaluations << " evaluations, "
    << std::fixed << std::setprecision(1) << w.elapsed_s
    << " s): " << ObjectiveText(objective, w.objective, map.horizon()) << " at "
    << Brief(mc, w.worst) << "\n";
  if (gi >= 0)
    s << "  grid (" << grid_rows.size() << " cells): "
      << ObjectiveText(objective, cmp["grid"]["objective"].get<double>(), map.horizon()) << " at "
      << Brief(mc, grid_rows[gi]) << "\n";
  if (mi >= 0)
    s << "  Monte Carlo (" << samples << " samples, seed " << seed << "): "
      << ObjectiveText(objective, cmp["montecarlo"]["objective"].get<double>(), map.horizon())
      << " at sample " << mc_rows[mi].index << "\n";
  s << "  worst point: " << w.worst.outcomes.front().step.Brief() << "\n";
  s << "  rerun: " << SimulateCommand(run, w.worst.point, Name(kind)) << "\n";
  s << "wrote " << out.Path("worstcase.json") << ", " << out.Path("search.csv") << ", "
    << out.Path("config.json");
  for (const auto& f : figures) s << ", " << out.Path(f);
  s << "\n";
  std::cout << s.str();
  return 0;
}

}  // namespace

void RegisterWorstCase(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<WorstCaseCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "worstcase",
      "worst case of one controller over the uncertainty box of montecarlo.parameters "
      "(global search, then COBYLA), against a grid and the Monte Carlo samples");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "registered controller")->required();
  sub->add_option("--objective", o->objective, "what to maximise: overshoot, J or settle1")
      ->type_name("{overshoot,J,settle1}")
      ->capture_default_str();
  sub->add_option("--algorithm", o->algorithm,
                  "global search: ga or isres (default: montecarlo.worst_case.algorithm)")
      ->type_name("{ga,isres}");
  sub->add_option("--samples", o->samples,
                  "Monte Carlo samples to compare with (0: none; default montecarlo.samples)")
      ->check(IntegerIn(0, 1000000000));
  sub->add_option("--seed", o->seed, "their seed (default: montecarlo.seed)")
      ->check(IntegerIn(0, 9007199254740992LL));
  sub->add_option("--grid-points", o->grid_points,
                  "points per parameter of the reference grid (0: none; default "
                  "montecarlo.worst_case.grid_points)")
      ->check(IntegerIn(0, 1000));
  sub->add_option("--threads", o->threads, "worker threads (0: all cores, 1: serial)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  AddCommonFlags(sub, &o->f, true, "the search's convergence, .png and .svg", "progress lines");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
