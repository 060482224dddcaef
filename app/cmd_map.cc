// adaptune map: robust-performance maps (paper Figs. 12-13). Every controller on every cell of
// a grid of truth-plant parameters, a 1 g step classified into handling-quality levels.
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/version.h"
#include "app/common.h"
#include "app/map_output.h"
#include "app/mpi.h"

namespace adaptune::cli {
namespace {

struct MapCliOptions {
  CaseOptions c;
  std::optional<std::string> controllers;  // not given: map.controllers
  std::vector<std::string> axes;
  std::string grid;  // empty: map.default_grid
  int threads = 0;
  std::string out;
  CommonFlags f;
  std::optional<std::string> shard;  // --shard I/N
};

// Axis labels for figures (gnuplot enhanced text, UTF-8).
std::string AxisLabel(const std::string& path) {
  static const std::map<std::string, std::string> labels = {
      {"plant.Za", "Z_α (plant.Za, 1/s)"},
      {"plant.Zq", "Z_q (plant.Zq)"},
      {"plant.Ma", "M_α (plant.Ma, 1/s^2)"},
      {"plant.Mq", "M_q (plant.Mq, 1/s)"},
      {"plant.Ze", "Z_η (plant.Ze, 1/s)"},
      {"plant.Me", "M_η (plant.Me, 1/s^2)"},
      {"plant.lambda", "control effectiveness λ (plant.lambda)"},
      {"plant.pitch_break", "pitch break (plant.pitch\\_break: 0 off, 1 on)"},
      {"step.amplitude", "step amplitude (step.amplitude, g)"}};
  const auto it = labels.find(path);
  return it == labels.end() ? path : it->second;
}

// A short symbol for titles.
std::string Symbol(const std::string& path) {
  static const std::map<std::string, std::string> names = {
      {"plant.Za", "Z_α"},
      {"plant.Zq", "Z_q"},
      {"plant.Ma", "M_α"},
      {"plant.Mq", "M_q"},
      {"plant.Ze", "Z_η"},
      {"plant.Me", "M_η"},
      {"plant.lambda", "λ"},
      {"plant.pitch_break", "the pitch break"},
      {"step.amplitude", "the step amplitude"}};
  const auto it = names.find(path);
  return it == names.end() ? path : it->second;
}

std::string Coordinates(const MapResult& m, size_t k) {
  const auto c = m.Coordinates(k);
  std::string s;
  for (size_t i = 0; i < c.size(); ++i) {
    s += i ? " " : "";
    s += m.axes[i].path + "=" + FormatNumber(c[i]);
  }
  return s;
}

// Cell edges of one axis: midpoints between values, the outer cells as wide as their
// neighbours.
std::vector<double> Edges(const std::vector<double>& v) {
  std::vector<double> e(v.size() + 1);
  for (size_t i = 1; i < v.size(); ++i) e[i] = 0.5 * (v[i - 1] + v[i]);
  e.front() = v[0] - 0.5 * (v[1] - v[0]);
  e.back() = v.back() + 0.5 * (v.back() - v[v.size() - 2]);
  return e;
}

std::string Terminal(bool svg) {
  return svg ? "set terminal svg size 1000,760 dynamic enhanced font 'Sans,12' background "
               "rgb 'white'\n"
             : "set terminal pngcairo size 1000,760 enhanced font 'Sans,11'\n";
}

std::string Pct(double f) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(0) << 100.0 * f << " %";
  return os.str();
}

std::string ScenarioText(const MapParams& p) {
  return FormatNumber(p.step_amplitude) + " g step at " + FormatNumber(p.step_time) +
         " s, pitch break " + (p.pitch_break ? "on" : "off");
}

// Heat maps of levels, one per controller; the baseline's level boundaries (the edges between
// cells of different baseline level, drawn on the cell edges) over the adaptive ones.
std::string HeatMapScript(const MapResult& m, const MapParams& p, const std::vector<double>& nom,
                          const std::vector<std::pair<std::string, std::string>>& files) {
  const auto& ax = m.axes[0].values;
  const auto& ay = m.axes[1].values;
  const auto ex = Edges(ax), ey = Edges(ay);
  const size_t nx = ax.size(), ny = ay.size();
  std::ostringstream g;
  g << std::setprecision(17);
  const int b = m.Find(ControllerKind::kBaseline);
  // Boundary k (k = 1..3) separates cells at level <= k from cells at level > k.
  std::array<std::ostringstream, 3> bounds;
  std::array<bool, 3> has_bound{};
  if (b >= 0) {
    auto level = [&](size_t i, size_t j) { return m.outcomes[b][i * ny + j].level; };
    auto segment = [&](int la, int lb, double x0, double y0, double x1, double y1) {
      for (int k = std::min(la, lb); k < std::max(la, lb); ++k) {
        bounds[k - 1] << x0 << ' ' << y0 << '\n' << x1 << ' ' << y1 << "\n\n";
        has_bound[k - 1] = true;
      }
    };
    for (size_t i = 0; i < nx; ++i) {
      for (size_t j = 0; j < ny; ++j) {
        if (i + 1 < nx)
          segment(level(i, j), level(i + 1, j), ex[i + 1], ey[j], ex[i + 1], ey[j + 1]);
        if (j + 1 < ny)
          segment(level(i, j), level(i, j + 1), ex[i], ey[j + 1], ex[i + 1], ey[j + 1]);
      }
    }
  }
  for (int k = 0; k < 3; ++k)
    if (has_bound[k]) g << "$bound" << k + 1 << " << EOD\n" << bounds[k].str() << "EOD\n";
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    g << "$cells" << c << " << EOD\n";
    for (size_t i = 0; i < nx; ++i)
      for (size_t j = 0; j < ny; ++j) {
        const CellOutcome& o = m.outcomes[c][i * ny + j];
        g << ax[i] << ' ' << ay[j] << ' ' << ex[i] << ' ' << ex[i + 1] << ' ' << ey[j] << ' '
          << ey[j + 1] << ' ' << kLevelRgb[o.level - 1] << ' '
          << (o.status == SimStatus::kDiverged ? 1 : 0) << '\n';
      }
    g << "EOD\n";
  }
  const bool nominal_inside =
      nom[0] >= ex.front() && nom[0] <= ex.back() && nom[1] >= ey.front() && nom[1] <= ey.back();
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    const auto n = m.LevelCounts(c);
    const double total = static_cast<double>(m.num_cells());
    for (bool svg : {false, true}) {
      g << "reset\n"
        << Terminal(svg) << "set output " << GnuplotFile(svg ? files[c].second : files[c].first)
        << "\n"
        << "set encoding utf8\n"
        << "set title "
        << GnuplotString(std::string(Name(m.controllers[c])) + ": HQ levels, " + ScenarioText(p) +
                         "\nlevel 1 in " + Pct(n[0] / total) + ", 2 in " + Pct(n[1] / total) +
                         ", 3 in " + Pct(n[2] / total) + ", worse in " + Pct(n[3] / total) +
                         " of " + std::to_string(m.num_cells()) + " cells")
        << "\n"
        << "set xlabel " << GnuplotString(AxisLabel(m.axes[0].path)) << "\n"
        << "set ylabel " << GnuplotString(AxisLabel(m.axes[1].path)) << "\n"
        << "set xrange [" << ex.front() << ":" << ex.back() << "]\n"
        << "set yrange [" << ey.front() << ":" << ey.back() << "]\n"
        << "set key outside right top box opaque\nset tics out\nset border front\n"
        << "plot $cells" << c
        << " using 1:2:3:4:5:6:7 with boxxyerror fs solid 1.0 noborder lc rgb variable notitle";
      for (int l = 0; l < 4; ++l)
        g << ", keyentry with boxes fs solid 1.0 lc rgb '" << kLevelColour[l] << "' title '"
          << (l < 3 ? "level " + std::to_string(l + 1) : std::string("worse than 3")) << "'";
      if (m.Diverged(c) > 0)
        g << ", $cells" << c
          << " using 1:($8 > 0 ? $2 : NaN) with points pt 2 ps 0.9 lc rgb 'black' "
             "title 'diverged'";
      if (static_cast<int>(c) != b) {
        static const char* styles[3] = {"lw 3.5 dt 1", "lw 2.5 dt 2", "lw 2 dt 3"};
        for (int k = 0; k < 3; ++k)
          if (has_bound[k])
            g << ", $bound" << k + 1 << " with lines " << styles[k]
              << " lc rgb 'black' title 'baseline level-" << k + 1 << " boundary'";
      }
      if (nominal_inside)
        g << ", '+' using (" << nom[0] << "):(" << nom[1]
          << ") every ::0::0 with points pt 7 ps 1.6 lc rgb 'white' notitle"
          << ", '+' using (" << nom[0] << "):(" << nom[1]
          << ") every ::0::0 with points pt 6 ps 1.6 lw 2 lc rgb 'black' title 'nominal plant'";
      g << "\nset output\n";
    }
  }
  return g.str();
}

// Fig. 13: the four metrics against the single parameter, the level bands shaded; metrics that
// are never reached, or lie beyond the plotted range, are drawn at the top of the panel.
std::string MetricsScript(const MapResult& m, const MapParams& p,
                          const std::array<LevelBound, 3>& lv, const std::string& png,
                          const std::string& svg) {
  const auto& x = m.axes[0].values;
  struct Panel {
    const char* title;
    std::array<double, 3> bounds;
    double scale;
    double (*get)(const StepMetrics&);
  };
  const std::array<Panel, 4> panels = {{
      {"overshoot (%)",
       {100 * lv[0].overshoot, 100 * lv[1].overshoot, 100 * lv[2].overshoot},
       100.0,
       [](const StepMetrics& s) { return s.overshoot; }},
      {"80 % rise time (s)",
       {lv[0].rise80_s, lv[1].rise80_s, lv[2].rise80_s},
       1.0,
       [](const StepMetrics& s) { return s.rise80_s; }},
      {"5 % settling time (s)",
       {lv[0].settle5_s, lv[1].settle5_s, lv[2].settle5_s},
       1.0,
       [](const StepMetrics& s) { return s.settle5_s; }},
      {"1 % settling time (s)",
       {lv[0].settle1_s, lv[1].settle1_s, lv[2].settle1_s},
       1.0,
       [](const StepMetrics& s) { return s.settle1_s; }},
  }};
  static const char* colours[3] = {"black", "#1f5bd1", "#c51b8a"};
  static const int points[3] = {7, 5, 9};
  std::ostringstream g;
  g << std::setprecision(17);
  // Columns: x, then for each controller the four plotted values.
  g << "$metrics << EOD\n";
  for (size_t k = 0; k < x.size(); ++k) {
    g << x[k];
    for (size_t c = 0; c < m.controllers.size(); ++c) {
      const StepMetrics& s = m.outcomes[c][k].metrics;
      for (int i = 0; i < 4; ++i) {
        const double top = 1.2 * panels[i].bounds[2];
        const double v = panels[i].get(s) * panels[i].scale;
        g << ' '
          << (std::isfinite(v) && !m.outcomes[c][k].metrics.diverged ? std::min(v, top) : top);
      }
    }
    g << '\n';
  }
  g << "EOD\n";
  const double span = x.back() - x.front();
  for (bool is_svg : {false, true}) {
    g << "reset\n"
      << (is_svg ? "set terminal svg size 1200,900 dynamic enhanced font 'Sans,12' background "
                   "rgb 'white'\n"
                 : "set terminal pngcairo size 1200,900 enhanced font 'Sans,11'\n")
      << "set output " << GnuplotFile(is_svg ? svg : png) << "\nset encoding utf8\n"
      << "set multiplot layout 2,2 title "
      << GnuplotString(
             "HQ metrics against " + Symbol(m.axes[0].path) + ", " + ScenarioText(p) +
             "\nbands: level 1 (green), 2, 3, worse than 3 (red); never reached, diverged or "
             "beyond the panel: drawn at the top")
      << "\n"
      << "set xlabel " << GnuplotString(AxisLabel(m.axes[0].path)) << "\n"
      << "set xrange [" << x.front() - 0.02 * span << ":" << x.back() + 0.02 * span << "]\n"
      << "set grid front\nset tics out\n";
    for (int i = 0; i < 4; ++i) {
      const Panel& pn = panels[i];
      const double top = 1.25 * pn.bounds[2];
      const std::array<double, 5> edges = {0.0, pn.bounds[0], pn.bounds[1], pn.bounds[2], top};
      g << "unset object\nset ylabel '" << pn.title << "'\nset yrange [0:" << top << "]\n";
      for (int l = 0; l < 4; ++l)
        g << "set object " << l + 1 << " rect from graph 0, first " << edges[l]
          << " to graph 1, first " << edges[l + 1] << " behind fc rgb '" << kLevelColour[l]
          << "' fs solid 0.35 noborder\n";
      g << (i == 0 ? "set key top left box opaque\n" : "unset key\n") << "plot ";
      for (size_t c = 0; c < m.controllers.size(); ++c)
        g << (c ? ", " : "") << "$metrics using 1:" << 2 + 4 * c + i << " with linespoints lw 2 pt "
          << points[c % 3] << " ps 0.8 lc rgb '" << colours[c % 3] << "' title '"
          << Name(m.controllers[c]) << "'";
      g << "\n";
    }
    g << "unset multiplot\nset output\n";
  }
  return g.str();
}

// map.criterion per cell: level (null: not evaluated), value, and the cells per level 1..N,
// worse than N and not evaluated (N: the levels the criterion's boundaries define).
Json CriterionArrays(const MapResult& m, size_t c) {
  const CriterionOutcome& nominal = *m.nominal[c].criterion;
  const int defined = nominal.verdict.defined;
  Json level = Json::array(), value = Json::array(), reason = Json::array();
  std::vector<size_t> counts(defined + 2, 0);
  for (const CellOutcome& o : m.outcomes[c]) {
    const CriterionOutcome& k = *o.criterion;
    level.push_back(k.verdict.evaluated() ? Json(k.verdict.level) : Json(nullptr));
    value.push_back(std::isfinite(k.value) ? Json(k.value) : Json(nullptr));
    reason.push_back(k.verdict.reason);
    ++counts[k.verdict.evaluated() ? k.verdict.level - 1 : defined + 1];
  }
  return Json{{"name", Name(nominal.criterion)},
              {"levels_defined", defined},
              {"level", level},
              {"value", value},
              {"reason", reason},
              {"level_counts", counts},
              {"level_counts_order", "levels 1.." + std::to_string(defined) + ", worse than " +
                                         std::to_string(defined) + ", not evaluated"}};
}

Json OutcomeArrays(const MapResult& m, size_t c) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  Json level = Json::array(), status = Json::array(), os = Json::array(), r80 = Json::array(),
       s5 = Json::array(), s1 = Json::array();
  for (const CellOutcome& o : m.outcomes[c]) {
    level.push_back(o.level);
    status.push_back(Name(o.status));
    os.push_back(100.0 * o.metrics.overshoot);
    r80.push_back(num(o.metrics.rise80_s));
    s5.push_back(num(o.metrics.settle5_s));
    s1.push_back(num(o.metrics.settle1_s));
  }
  const auto n = m.LevelCounts(c);
  Json fractions = Json::array();
  for (size_t v : n) fractions.push_back(static_cast<double>(v) / m.num_cells());
  Json j{{"level", level},
         {"status", status},
         {"overshoot_pct", os},
         {"rise80_s", r80},
         {"settle5_s", s5},
         {"settle1_s", s1},
         {"level_counts", {n[0], n[1], n[2], n[3]}},
         {"level_fractions", fractions},
         {"diverged", m.Diverged(c)},
         {"nominal", ToJson(m.nominal[c])}};
  if (m.nominal[c].criterion) j["criterion"] = CriterionArrays(m, c);
  return j;
}

int Run(const MapCliOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const MapParams p = ReadMapParams(cfg);
  const std::vector<ControllerKind> controllers =
      o.controllers ? ParseControllerList(*o.controllers) : p.controllers;
  RequireThat(o.axes.empty() || o.grid.empty(), "--grid", "cannot be combined with --axis");
  std::vector<MapAxis> axes;
  std::string grid_name;
  if (!o.axes.empty()) {
    for (const auto& spec : o.axes) axes.push_back(ParseAxisSpec(spec));
    ValidateAxes(cfg, p, axes, "--axis");
  } else {
    grid_name = o.grid.empty() ? p.default_grid : o.grid;
    std::string names;
    for (const auto& [name, g] : p.grids) {
      names += names.empty() ? "" : ", ";
      names += name;
    }
    RequireThat(p.grids.count(grid_name) == 1, "--grid",
                "\"" + grid_name + "\" is not a grid of map.grids (" + names + ")");
    axes = p.grids.at(grid_name);
  }
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0");
  OutputDir out(o.out);

  if (mpi::IsWorker()) {
    const MapRunner runner(cfg, p, axes, controllers);
    return mpi::Serve([&](const std::string& task) { return runner.RunTask(task); });
  }
  ProgressPrinter printer("map", o.f.quiet);
  MapOptions mo;
  mo.remote = mpi::Distributor();
  mo.threads = o.threads;
  const int threads = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();
  mo.progress = [&printer](size_t d, size_t t) { printer(d, t); };
  std::optional<std::pair<size_t, size_t>> shard;
  if (o.shard) {
    shard = ParseShardSpec(*o.shard, "--shard");
    MapResult probe;
    probe.axes = axes;
    const ShardRange r = ShardOf(probe.num_cells(), shard->first, shard->second);
    mo.cell_begin = r.begin;
    mo.cell_end = r.end;
  }
  const MapResult m = EvaluateMap(cfg, p, axes, controllers, mo);
  const size_t runs = (m.cell_end - m.cell_begin) * m.controllers.size() + m.controllers.size() + 1;
  Json timing = {{"threads", threads}, {"runs", runs}};
  if (mpi::Size() > 1) timing["ranks"] = mpi::Size();
  timing["process_cpu_s"] = ProcessCpuSeconds();  // this process (rank 0 under mpirun)
  if (shard) {
    WriteMapShard(out, cfg, grid_name, m, shard->first, shard->second, timing);
    if (!o.f.quiet)
      std::cerr << "map: shard " << shard->first << "/" << shard->second << ": cells ["
                << m.cell_begin << ", " << m.cell_end << ") of " << m.num_cells() << ", " << runs
                << " runs in " << FormatNumber(m.elapsed_s) << " s; wrote "
                << out.Path(kMapShardFile) << " (adaptune merge combines the shards)\n";
    return 0;
  }
  const std::string threads_text =
      std::to_string(threads) + (threads == 1 ? " thread" : " threads");
  return WriteMapResults(out, cfg, p, m, grid_name, o.f.plot, timing, threads_text);
}

}  // namespace

int WriteMapResults(const OutputDir& out, const CaseConfig& cfg, const MapParams& p,
                    const MapResult& m, const std::string& grid_name, bool plot, const Json& timing,
                    const std::string& threads_text) {
  const MapCell nominal = MakeCell(cfg, p, {}, {});
  const std::vector<double> nominal_coords = NominalCoordinates(cfg, p, m.axes);
  const std::vector<Regression> worse = m.WorseThanBaseline();

  out.Create();
  out.WriteJson("config.json", cfg.resolved);
  const std::string rerun = "adaptune simulate --config " + ShellQuote(out.Path("config.json")) +
                            " --controller <controller> --command <command> --horizon " +
                            FormatNumber(p.horizon()) +
                            " --set <set[0]> --set <set[1]> ... --out <dir>";

  // map.csv: one row per controller and cell, cells in row-major order.
  std::ostringstream csv;
  csv << "controller";
  for (const auto& a : m.axes) csv << ',' << a.path;
  // Overshoot in percent, as on the console and in the figures.
  csv << ",overshoot_pct,rise80_s,settle5_s,settle1_s,level,status";
  if (p.criterion) csv << ",criterion_value,criterion_level";
  csv << '\n';
  for (size_t c = 0; c < m.controllers.size(); ++c)
    for (size_t k = 0; k < m.num_cells(); ++k) {
      const CellOutcome& r = m.outcomes[c][k];
      csv << Name(m.controllers[c]);
      for (double v : m.Coordinates(k)) csv << ',' << Csv(v);
      csv << ',' << Csv(100.0 * r.metrics.overshoot) << ',' << Csv(r.metrics.rise80_s) << ','
          << Csv(r.metrics.settle5_s) << ',' << Csv(r.metrics.settle1_s) << ',' << r.level << ','
          << Name(r.status);
      // The criterion's level, empty when it was not evaluated.
      if (r.criterion)
        csv << ',' << Csv(r.criterion->value) << ','
            << (r.criterion->verdict.evaluated() ? std::to_string(r.criterion->verdict.level)
                                                 : std::string());
      csv << '\n';
    }
  out.WriteText("map.csv", csv.str());

  // Figures: heat maps for 2-D grids, metric curves for 1-D grids.
  std::vector<std::string> figures;
  if ((m.axes.size() == 1 || m.axes.size() == 2) && WillPlot(plot, "map")) {
    std::vector<std::pair<std::string, std::string>> tmp, final_names;
    std::string script;
    if (m.axes.size() == 2) {
      for (auto k : m.controllers) {
        const std::string base = std::string("levels_") + Name(k);
        final_names.push_back({base + ".png", base + ".svg"});
        tmp.push_back({out.Path(base + ".png.tmp"), out.Path(base + ".svg.tmp")});
      }
      script = HeatMapScript(m, p, nominal_coords, tmp);
    } else {
      final_names.push_back({"metrics.png", "metrics.svg"});
      tmp.push_back({out.Path("metrics.png.tmp"), out.Path("metrics.svg.tmp")});
      script = MetricsScript(m, p, cfg.levels, tmp[0].first, tmp[0].second);
    }
    std::vector<std::string> paths;
    for (const auto& [png, svg] : final_names) {
      figures.push_back(png);
      figures.push_back(svg);
      paths.push_back(out.Path(png));
      paths.push_back(out.Path(svg));
    }
    RunGnuplot(script, out.dir(), paths);
  }

  Json jaxes = Json::array();
  for (const auto& a : m.axes) jaxes.push_back(ToJson(a));
  Json cells = Json::array();
  for (size_t k = 0; k < m.num_cells(); ++k) {
    const MapCell cell = MakeCell(cfg, p, m.axes, m.Coordinates(k));
    cells.push_back({{"index", k},
                     {"coords", cell.coords},
                     {"set", cell.overrides},
                     {"command", cell.command}});
  }
  Json per = Json::object();
  for (size_t c = 0; c < m.controllers.size(); ++c)
    per[Name(m.controllers[c])] = OutcomeArrays(m, c);
  Json jworse = Json::array();
  for (const Regression& r : worse)
    jworse.push_back({{"controller", Name(r.controller)},
                      {"cell", r.cell},
                      {"coords", m.Coordinates(r.cell)},
                      {"level", r.level},
                      {"baseline_level", r.baseline_level}});
  Json jmap = {
      {"scenario",
       {{"step_time_s", p.step_time},
        {"step_amplitude_g", p.step_amplitude},
        {"horizon_s", p.horizon()},
        {"pitch_break", p.pitch_break},
        {"dt_s", cfg.sim.dt},
        {"tau_s", cfg.input.tau}}},
      {"grid", grid_name.empty() ? Json(nullptr) : Json(grid_name)},
      {"axes", jaxes},
      {"shape", m.shape()},
      {"order", "row-major: cell k has the last axis varying fastest; arrays are indexed by k"},
      {"levels", "1, 2, 3, or 4 for worse than level 3 (always 4 when diverged)"},
      {"controllers", per},
      {"cells", cells},
      {"nominal",
       {{"coords", nominal_coords},
        {"set", nominal.overrides},
        {"command", nominal.command},
        {"desired", ToJson(m.desired)}}},
      {"worse_than_baseline", jworse},
      {"rerun", rerun},
      {"figures", figures},
      {"timing", timing},
      {"provenance", Provenance(cfg)}};
  StampResult(&jmap, formats::kMap, m.elapsed_s);
  out.WriteJson("map.json", jmap);

  // Summary.
  std::ostringstream s;
  s << "map: " << m.num_cells() << " cells";
  for (size_t i = 0; i < m.axes.size(); ++i)
    s << (i ? " x " : " (") << m.axes[i].path << " " << m.axes[i].values.size() << " points in ["
      << FormatNumber(m.axes[i].values.front()) << ", " << FormatNumber(m.axes[i].values.back())
      << "]";
  s << "), " << ScenarioText(p) << ", " << FormatNumber(p.horizon()) << " s runs\n";
  const size_t runs = m.num_cells() * m.controllers.size() + m.controllers.size() + 1;
  s << std::fixed << std::setprecision(2) << "evaluated " << runs << " runs in " << m.elapsed_s
    << " s (" << 1000.0 * m.elapsed_s / runs << " ms per run, " << threads_text << ")\n";
  s << "fraction of cells at level     1      2      3  worse  (diverged)\n";
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    const auto n = m.LevelCounts(c);
    s << "  " << std::left << std::setw(27) << Name(m.controllers[c]) << std::right;
    for (size_t v : n) s << std::setw(7) << std::setprecision(3) << double(v) / m.num_cells();
    s << "  (" << m.Diverged(c) << ")\n";
  }
  s << std::defaultfloat << std::setprecision(6);
  if (p.criterion) {
    s << "map.criterion " << Name(*p.criterion)
      << ", cells per level (1..N, worse, not evaluated):";
    for (size_t c = 0; c < m.controllers.size(); ++c) {
      std::vector<size_t> n(m.nominal[c].criterion->verdict.defined + 2, 0);
      for (const CellOutcome& o : m.outcomes[c])
        ++n[o.criterion->verdict.evaluated() ? o.criterion->verdict.level - 1 : n.size() - 1];
      s << (c ? ";" : "") << " " << Name(m.controllers[c]);
      for (size_t i = 0; i < n.size(); ++i) s << (i ? "/" : " ") << n[i];
    }
    s << "\n";
  }
  s << "nominal plant (" << (nominal.overrides.empty() ? "" : nominal.overrides[0]) << "):\n";
  for (size_t c = 0; c < m.controllers.size(); ++c)
    s << "  " << std::left << std::setw(9) << Name(m.controllers[c]) << std::right
      << m.nominal[c].Brief() << "\n";
  s << "  desired  " << m.desired.Brief() << "\n";
  if (m.Find(ControllerKind::kBaseline) < 0) {
    s << "adaptive worse than baseline: baseline not mapped\n";
  } else {
    const size_t b = m.Find(ControllerKind::kBaseline);
    s << "adaptive against baseline, by level:";
    for (size_t c = 0; c < m.controllers.size(); ++c) {
      if (!IsAdaptive(m.controllers[c])) continue;
      size_t better = 0, same = 0;
      for (size_t k = 0; k < m.num_cells(); ++k) {
        better += m.outcomes[c][k].level < m.outcomes[b][k].level;
        same += m.outcomes[c][k].level == m.outcomes[b][k].level;
      }
      s << " " << Name(m.controllers[c]) << " better in " << better << ", same level in " << same
        << ";";
    }
    s << "\n";
    s << "adaptive worse than baseline: " << worse.size() << " cell(s)";
    for (size_t c = 0; c < m.controllers.size(); ++c)
      if (IsAdaptive(m.controllers[c]))
        s << ", " << Name(m.controllers[c]) << " "
          << std::count_if(worse.begin(), worse.end(),
                           [&](const Regression& r) { return r.controller == m.controllers[c]; });
    s << "\n";
    const size_t show = std::min<size_t>(worse.size(), 20);
    for (size_t i = 0; i < show; ++i)
      s << "  " << std::left << std::setw(5) << Name(worse[i].controller) << std::right << " "
        << Coordinates(m, worse[i].cell) << ": level " << LevelName(worse[i].level) << ", baseline "
        << LevelName(worse[i].baseline_level) << "\n";
    if (worse.size() > show)
      s << "  ... and " << worse.size() - show << " more (map.json: worse_than_baseline)\n";
  }
  s << "wrote " << out.Path("map.json") << ", " << out.Path("map.csv") << ", "
    << out.Path("config.json");
  for (const auto& f : figures) s << ", " << out.Path(f);
  if (plot && m.axes.size() > 2) s << " (no figures for a " << m.axes.size() << "-D grid)";
  s << "\n";
  std::cout << s.str();
  return 0;
}

void WriteMapShard(const OutputDir& out, const CaseConfig& cfg, const std::string& grid_name,
                   const MapResult& m, size_t index, size_t count, const Json& timing) {
  Json jaxes = Json::array();
  for (const auto& a : m.axes) jaxes.push_back(ToJson(a));
  Json names = Json::array(), outcomes = Json::object(), nominal = Json::object();
  for (size_t c = 0; c < m.controllers.size(); ++c) {
    const std::string name = Name(m.controllers[c]);
    names.push_back(name);
    Json cells = Json::array();
    for (size_t k = m.cell_begin; k < m.cell_end; ++k)
      cells.push_back(ToExactJson(m.outcomes[c][k]));
    outcomes[name] = cells;
    nominal[name] = ToExactJson(m.nominal[c]);
  }
  Json shard_timing = timing;
  shard_timing["wall_time_s"] = m.elapsed_s;
  const Json shard = {{"format", {{"name", kMapShardFormat}, {"version", 1}}},
                      {"version", kVersion},
                      {"shard",
                       {{"index", index},
                        {"count", count},
                        {"cell_begin", m.cell_begin},
                        {"cell_end", m.cell_end},
                        {"num_cells", m.num_cells()}}},
                      {"grid", grid_name.empty() ? Json(nullptr) : Json(grid_name)},
                      {"axes", jaxes},
                      {"controllers", names},
                      {"outcomes", outcomes},
                      {"nominal", nominal},
                      {"desired", ToExactJson(m.desired)},
                      {"timing", shard_timing},
                      {"provenance", Provenance(cfg)}};
  out.Create();
  out.WriteJson("config.json", cfg.resolved);
  out.WriteJson(kMapShardFile, shard);
}

void RegisterMap(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<MapCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "map", "robust-performance maps: HQ levels of a step over a grid of plant parameters");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controllers", o->controllers,
                  "comma-separated registered controllers (default: map.controllers)");
  sub->add_option("--axis", o->axes,
                  "grid axis PATH=MIN:MAX:N or PATH=v1,v2,... (repeatable; PATH one of "
                  "plant.Za, plant.Zq, plant.Ma, plant.Mq, plant.Ze, plant.Me, plant.lambda, "
                  "plant.pitch_break, step.amplitude)")
      ->allow_extra_args(false);
  sub->add_option("--grid", o->grid,
                  "one of the config's map.grids (malpha_mq, lambda); default map.default_grid")
      ->check(NonEmpty());
  sub->add_option("--threads", o->threads, "worker threads (0: all cores, 1: serial)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  sub->add_option("--shard", o->shard,
                  "compute only shard I of N (cells by index, 0 <= I < N) into --out, for "
                  "`adaptune merge` to combine")
      ->type_name("I/N");
  AddCommonFlags(sub, &o->f, true,
                 "the level heat maps (2-D grids) or metric curves (1-D grids), .png and .svg",
                 "progress lines");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
