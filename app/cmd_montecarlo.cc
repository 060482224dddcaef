// adaptune montecarlo: dispersed robustness. Every uncertain parameter of montecarlo.parameters
// drawn at once, each sample flown on the map's step by every controller, the handling-quality
// levels counted with exact (Clopper-Pearson) 95 % intervals.
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <optional>
#include <sstream>

#include "adaptune/evaluators/monte_carlo.h"
#include "adaptune/report/montecarlo_io.h"
#include "adaptune/version.h"
#include "app/common.h"
#include "app/map_output.h"
#include "app/montecarlo_output.h"
#include "app/mpi.h"

namespace adaptune::cli {
namespace {

struct MonteCarloCliOptions {
  CaseOptions c;
  std::optional<std::string> controllers;  // not given: montecarlo.controllers
  std::optional<long> samples;             // not given: montecarlo.samples
  std::optional<std::uint64_t> seed;       // not given: montecarlo.seed
  std::vector<long> only;                  // evaluate only these sample indices
  bool tuning_command = false;
  int threads = 0;
  std::string out;
  std::optional<std::string> shard;  // --shard I/N
  CommonFlags f;
};

std::string Percent(double f) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << 100.0 * f;
  return os.str();
}

// Level fractions with their intervals: a group of four bars per controller.
std::string LevelsBody(const std::vector<ControllerKind>& ks,
                       const std::vector<LevelStatistics>& stats, long samples) {
  std::ostringstream g;
  g << std::setprecision(17) << "reset\nset encoding utf8\nset termoption noenhanced\n";
  g << "$levels << EOD\n";
  for (size_t c = 0; c < ks.size(); ++c)
    for (int l = 0; l < 4; ++l) {
      const auto [lo, hi] = stats[c].Interval(l);
      g << c + (l - 1.5) * 0.2 << ' ' << 100.0 * stats[c].Fraction(l) << ' ' << 100.0 * lo << ' '
        << 100.0 * hi << ' ' << kLevelRgb[l] << '\n';
    }
  g << "EOD\n";
  g << "set title "
    << GnuplotString("Dispersed robustness: fraction of " + std::to_string(samples) +
                     " samples at each handling-quality level, with 95 % Clopper-Pearson intervals")
    << "\nset ylabel 'fraction of samples (%)'\nset yrange [0:105]\nset xrange [-0.6:"
    << ks.size() - 0.4 << "]\nset grid ytics\nset tics out\nset boxwidth 0.18\n"
    << "set key outside right top box opaque\nset xtics (";
  for (size_t c = 0; c < ks.size(); ++c)
    g << (c ? ", " : "") << GnuplotString(Name(ks[c])) << " " << c;
  g << ")\nplot $levels using 1:2:5 with boxes fs solid 0.9 border lc rgb 'black' lc rgb "
       "variable notitle, $levels using 1:2:3:4 with yerrorbars pt 0 lw 1.5 lc rgb 'black' "
       "title '95 % interval'";
  for (int l = 0; l < 4; ++l)
    g << ", keyentry with boxes fs solid 0.9 lc rgb '" << kLevelColour[l] << "' title '"
      << (l < 3 ? "level " + std::to_string(l + 1) : std::string("worse than 3")) << "'";
  g << "\n";
  return g.str();
}

// The two parameters with the largest |rank correlation| with the overshoot, the samples
// coloured by level; diverged samples crossed; the nominal case as a ring.
std::string ScatterBody(const MonteCarloParams& mc, const std::vector<DispersedResult>& rows,
                        size_t c, ControllerKind k, const std::vector<double>& rho,
                        const std::vector<double>& nominal) {
  // Axes: the continuous parameters first (a bernoulli one is two lines of points, not a plane).
  std::vector<size_t> order(rho.size());
  std::iota(order.begin(), order.end(), size_t{0});
  auto discrete = [&](size_t i) {
    return mc.parameters[i].distribution == Distribution::kBernoulli;
  };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (discrete(a) != discrete(b)) return !discrete(a);
    return std::abs(rho[a]) > std::abs(rho[b]);
  });
  const size_t ix = order[0], iy = order.size() > 1 ? order[1] : order[0];
  std::ostringstream g;
  g << std::setprecision(17)
    << "reset\nset encoding utf8\nset termoption noenhanced\n$pts << EOD\n";
  for (const DispersedResult& r : rows) {
    if (!r.ok()) continue;
    const CellOutcome& o = r.outcomes[c].step;
    g << r.point.values[ix] << ' ' << r.point.values[iy] << ' ' << kLevelRgb[o.level - 1] << ' '
      << (o.status == SimStatus::kDiverged ? 1 : 0) << '\n';
  }
  g << "EOD\n";
  auto label = [&](size_t i) {
    std::ostringstream os;
    os << mc.parameters[i].path << " (rank correlation with the overshoot " << std::fixed
       << std::setprecision(2) << rho[i] << ")";
    return os.str();
  };
  g << "set title "
    << GnuplotString(std::string(Name(k)) +
                     ": levels over the two parameters that matter most (largest |rank "
                     "correlation| with the overshoot" +
                     (order.size() > 1 && discrete(order.back()) ? ", continuous parameters" : "") +
                     ")")
    << "\nset xlabel " << GnuplotString(label(ix)) << "\nset ylabel " << GnuplotString(label(iy))
    << "\nset key outside right top box opaque\nset tics out\nset grid\n"
    << "plot $pts using 1:2:3 with points pt 7 ps 0.6 lc rgb variable notitle";
  for (int l = 0; l < 4; ++l)
    g << ", keyentry with points pt 7 ps 1.2 lc rgb '" << kLevelColour[l] << "' title '"
      << (l < 3 ? "level " + std::to_string(l + 1) : std::string("worse than 3")) << "'";
  g << ", $pts using 1:($4 > 0 ? $2 : NaN) with points pt 2 ps 0.8 lc rgb 'black' "
       "title 'diverged'";
  g << ", '+' using (" << nominal[ix] << "):(" << nominal[iy]
    << ") every ::0::0 with points pt 6 ps 2 lw 2 lc rgb 'black' title 'nominal case'\n";
  return g.str();
}

int Run(const MonteCarloCliOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const MapParams map = ReadMapParams(cfg);
  MonteCarloParams mc = ReadMonteCarloParams(cfg);
  if (o.tuning_command) mc.tuning_command = true;
  const std::vector<ControllerKind> controllers =
      o.controllers ? ParseControllerList(*o.controllers) : mc.controllers;
  const long samples = o.samples.value_or(mc.samples);
  Require(samples >= 1 && samples <= mc.max_samples, "--samples", static_cast<double>(samples),
          "1 <= --samples <= montecarlo.max_samples = " + std::to_string(mc.max_samples));
  const std::uint64_t seed = o.seed.value_or(mc.seed);
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0");
  std::vector<std::uint64_t> indices;
  std::optional<std::pair<size_t, size_t>> shard;
  if (o.shard) {
    RequireThat(o.only.empty(), "--shard", "cannot be combined with --only");
    shard = ParseShardSpec(*o.shard, "--shard");
    const ShardRange r = ShardOf(static_cast<size_t>(samples), shard->first, shard->second);
    for (size_t k = r.begin; k < r.end; ++k) indices.push_back(k);
  } else if (o.only.empty()) {
    indices.resize(samples);
    std::iota(indices.begin(), indices.end(), std::uint64_t{0});
  } else {
    for (long k : o.only) {
      Require(k >= 0 && k < samples, "--only", static_cast<double>(k),
              "0 <= --only < --samples = " + std::to_string(samples));
      indices.push_back(static_cast<std::uint64_t>(k));
    }
    std::sort(indices.begin(), indices.end());
    indices.erase(std::unique(indices.begin(), indices.end()), indices.end());
  }
  OutputDir out(o.out);
  // Under mpirun: the other ranks evaluate one sample per item and send its samples.csv row
  // (every number exact), which rank 0 reads back (app/mpi.h).
  const MonteCarloRun row_run{cfg, map, mc, controllers, seed, samples, "config.json"};
  auto evaluate_one = [&](const std::string& item) {
    ByteReader r(item);
    const auto k = r.Get<std::uint64_t>();
    if (!r.done() || k >= static_cast<std::uint64_t>(samples))
      throw std::runtime_error("not a sample of this study");
    MonteCarloOptions one;
    one.threads = 1;
    return SamplesCsv(row_run, EvaluateSamples(cfg, map, mc, controllers, seed, {k}, one));
  };
  if (mpi::IsWorker()) return mpi::Serve(evaluate_one);
  const RemoteBatch distributor = mpi::Distributor();

  ProgressPrinter printer("montecarlo", o.f.quiet);
  MonteCarloOptions mo;
  mo.threads = o.threads;
  mo.progress = [&printer](size_t d, size_t t) { printer(d, t); };
  const int threads = o.threads > 0 ? o.threads : tbb::this_task_arena::max_concurrency();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<DispersedResult> rows;
  if (distributor) {
    std::vector<std::string> items;
    for (std::uint64_t k : indices) items.push_back(ByteWriter().Put<std::uint64_t>(k).str());
    const std::vector<std::string> results = distributor(items);
    for (size_t i = 0; i < results.size(); ++i) {
      std::vector<DispersedResult> one = ParseSamplesCsv(row_run, results[i], "a rank's result");
      if (one.size() != 1 || one[0].index != indices[i])
        throw std::runtime_error("a rank returned the wrong sample");
      rows.push_back(std::move(one[0]));
    }
  } else {
    rows = EvaluateSamples(cfg, map, mc, controllers, seed, indices, mo);
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  Json timing = {{"threads", threads},
                 {"runs", rows.size() * controllers.size() * (mc.tuning_command ? 2 : 1)}};
  if (mpi::Size() > 1) timing["ranks"] = mpi::Size();
  if (shard) {
    const MonteCarloRun run{cfg, map, mc, controllers, seed, samples, out.Path("config.json")};
    Json names = Json::array();
    for (ControllerKind k : controllers) names.push_back(Name(k));
    Json st = timing;
    st["wall_time_s"] = elapsed;
    const Json j = {{"format", {{"name", kMonteCarloShardFormat}, {"version", 1}}},
                    {"version", kVersion},
                    {"shard",
                     {{"index", shard->first},
                      {"count", shard->second},
                      {"sample_begin", indices.empty() ? 0 : indices.front()},
                      {"sample_end", indices.empty() ? 0 : indices.back() + 1},
                      {"samples", samples}}},
                    {"seed", seed},
                    {"controllers", names},
                    {"tuning_command", mc.tuning_command},
                    {"timing", st},
                    {"provenance", Provenance(cfg)}};
    out.Create();
    out.WriteJson("config.json", cfg.resolved);
    out.WriteText("samples.csv", SamplesCsv(run, rows));
    out.WriteJson(kMapShardFile, j);
    if (!o.f.quiet)
      std::cerr << "montecarlo: shard " << shard->first << "/" << shard->second << ": "
                << rows.size() << " samples of " << samples << " in " << FormatNumber(elapsed)
                << " s; wrote " << out.Path(kMapShardFile)
                << " (adaptune merge combines the shards)\n";
    return 0;
  }
  return WriteMonteCarloResults(out, cfg, map, mc, controllers, seed, samples, rows, o.f.plot,
                                !o.only.empty(), threads, elapsed, timing);
}

}  // namespace

int WriteMonteCarloResults(const OutputDir& out, const CaseConfig& cfg, const MapParams& map,
                           const MonteCarloParams& mc,
                           const std::vector<ControllerKind>& controllers, std::uint64_t seed,
                           long samples, const std::vector<DispersedResult>& rows, bool plot,
                           bool only, int threads, double elapsed, const Json& timing) {
  out.Create();
  out.WriteJson("config.json", cfg.resolved);
  const MonteCarloRun run{cfg, map, mc, controllers, seed, samples, out.Path("config.json")};
  out.WriteText("samples.csv", SamplesCsv(run, rows));

  std::vector<LevelStatistics> stats;
  for (size_t c = 0; c < controllers.size(); ++c) stats.push_back(CountLevels(rows, c));
  const std::vector<double> nominal = NominalValues(cfg, map, mc);
  std::vector<std::string> figures;
  const size_t admissible = stats.empty() ? 0 : stats.front().samples;
  if (admissible > 0 && WillPlot(plot, "montecarlo")) {
    std::vector<std::pair<std::string, std::string>> figs = {
        {"levels", LevelsBody(controllers, stats, static_cast<long>(admissible))}};
    if (admissible >= 2)
      for (size_t c = 0; c < controllers.size(); ++c)
        figs.push_back({std::string("scatter_") + Name(controllers[c]),
                        ScatterBody(mc, rows, c, controllers[c], OvershootRankCorrelations(rows, c),
                                    nominal)});
    figures = DrawPngAndSvg(out, figs, "1100,760");
  }
  Json summary = SummaryJson(run, rows);
  summary["figures"] = figures;
  summary["timing"] = timing;
  StampResult(&summary, summary["format"].get<std::string>(), elapsed);
  out.WriteJson("summary.json", summary);

  std::ostringstream s;
  s << "montecarlo: " << rows.size() << " samples (seed " << seed;
  if (only) s << ", indices given by --only of " << samples;
  s << ") of " << mc.parameters.size() << " uncertain parameters, "
    << FormatNumber(map.step_amplitude) << " g step at " << FormatNumber(map.step_time) << " s";
  if (mc.tuning_command) s << ", and the tuning command";
  s << "\n";
  for (const auto& p : mc.parameters) s << "  " << p.Describe() << "\n";
  const size_t runs = rows.size() * controllers.size() * (mc.tuning_command ? 2 : 1);
  s << std::fixed << std::setprecision(2) << "evaluated " << runs << " runs in " << elapsed
    << " s (" << 1000.0 * elapsed / std::max<size_t>(runs, 1) << " ms per run, "
    << (threads > 0 ? std::to_string(threads) + (threads == 1 ? " thread" : " threads")
                    : std::string("shards merged, time summed"))
    << ")\n";
  const size_t bad = rows.size() - admissible;
  if (bad > 0) s << bad << " sample(s) the case refuses (summary.json: inadmissible)\n";
  s << "level fractions in % [95 % Clopper-Pearson interval] of " << admissible << " samples\n";
  for (size_t c = 0; c < controllers.size(); ++c) {
    s << "  " << std::left << std::setw(13) << Name(controllers[c]) << std::right;
    for (int l = 0; l < 4; ++l) {
      const auto [lo, hi] = stats[c].Interval(l);
      s << (l ? "  " : "") << (l < 3 ? "L" + std::to_string(l + 1) : std::string("worse")) << " "
        << Percent(stats[c].Fraction(l)) << " [" << Percent(lo) << ", " << Percent(hi) << "]";
    }
    s << "  diverged " << stats[c].diverged << "\n";
  }
  s << "wrote " << out.Path("samples.csv") << ", " << out.Path("summary.json") << ", "
    << out.Path("config.json");
  for (const auto& f : figures) s << ", " << out.Path(f);
  s << "\n";
  std::cout << s.str();
  return 0;
}

void RegisterMonteCarlo(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<MonteCarloCliOptions>();
  CLI::App* sub = app.add_subcommand(
      "montecarlo",
      "dispersed robustness: HQ level fractions with 95 % intervals over random samples of the "
      "uncertain parameters (montecarlo.parameters)");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controllers", o->controllers,
                  "comma-separated registered controllers (default: montecarlo.controllers, "
                  "else map.controllers)");
  sub->add_option("--samples", o->samples, "number of samples (default: montecarlo.samples)")
      ->check(IntegerIn(1, 1000000000));
  sub->add_option("--seed", o->seed, "sampling seed (default: montecarlo.seed)")
      ->check(IntegerIn(0, 9007199254740992LL));
  sub->add_option("--only", o->only,
                  "evaluate only these sample indices of the --samples (repeatable; the rerun "
                  "of one sample)")
      ->check(IntegerIn(0, 999999999))
      ->allow_extra_args(false);
  sub->add_flag("--tuning-command", o->tuning_command,
                "also fly the tuning command on every sample and report its cost J");
  sub->add_option("--threads", o->threads, "worker threads (0: all cores, 1: serial)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  sub->add_option("--out", o->out, "output directory")->type_name("DIR")->required();
  sub->add_option("--shard", o->shard,
                  "compute only shard I of N (samples by index, 0 <= I < N) into --out, for "
                  "`adaptune merge` to combine")
      ->type_name("I/N");
  AddCommonFlags(sub, &o->f, true,
                 "the level fractions with their intervals and the scatter plots, .png and .svg",
                 "progress lines");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
