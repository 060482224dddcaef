// adaptune tune: GA (or NLopt ISRES / GA + COBYLA) tuning of the adaptive gains under the
// time-delay-margin constraint, parallel, deterministic and resumable.
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/tune.h"
#include "app/common.h"
#include "app/mpi.h"

namespace adaptune::cli {
namespace {

namespace fs = std::filesystem;
using tuner::GaState;
using tuner::GenerationLog;
using tuner::Tuning;

// Command-line flags that set `tuner.<key>`; the value is parsed as JSON (else taken as a
// string), so validation names the config field whichever way a value came in.
struct TunerFlag {
  const char* flag;
  const char* key;
  const char* help;
  const char* type;  // CLI11's type name in --help
  bool allowed_on_resume;
};
constexpr TunerFlag kTunerFlags[] = {
    {"--algorithm", "algorithm", "ga, isres or ga+cobyla", "{ga,isres,ga+cobyla}", false},
    {"--seed", "seed", "master seed of every random draw", "INT", false},
    {"--population", "population", "population size (ISRES too)", "INT", false},
    {"--max-generations", "max_generations", "stop after this many generations", "INT", true},
    {"--max-stall-generations", "max_stall_generations",
     "stop after this many generations without improvement (0: never)", "INT", true},
    {"--function-tolerance", "function_tolerance",
     "relative improvement of the best that resets the stall count", "FLOAT", false},
    {"--max-evaluations", "max_evaluations", "evaluation budget (0: none)", "INT", true},
    {"--max-time", "max_time_s", "wall-time limit in s (0: none; not reproducible)", "FLOAT", true},
    {"--elite-fraction", "elite_fraction", "elites = ceil(fraction * population)", "FLOAT", false},
    {"--crossover-fraction", "crossover_fraction", "share of crossover children", "FLOAT", false},
    {"--tournament-size", "tournament_size", "individuals per tournament", "INT", false},
    {"--crossover", "crossover", "sbx, scattered or heuristic (MATLAB's crossoverheuristic)",
     "{sbx,scattered,heuristic}", false},
    {"--sbx-eta", "sbx_eta", "SBX distribution index", "FLOAT", false},
    {"--mutation", "mutation", "polynomial or uniform", "{polynomial,uniform}", false},
    {"--mutation-eta", "mutation_eta", "polynomial-mutation distribution index", "FLOAT", false},
    {"--mutation-probability", "mutation_probability", "per-gene mutation probability", "FLOAT",
     false},
    {"--initial-from-config", "initial_from_config",
     "true: the config's gains are individual 0 of the first population", "BOOLEAN", false},
    {"--polish-evaluations", "polish_evaluations", "ga+cobyla: COBYLA's evaluations", "INT", false},
    {"--cobyla-initial-step", "cobyla_initial_step", "COBYLA's first step / gene range", "FLOAT",
     false},
    {"--cobyla-xtol", "cobyla_xtol", "COBYLA's x tolerance (gene units)", "FLOAT", false},
    {"--screen-scan-step", "screen_scan_step",
     "scan step (s) of the margin check that screens individuals during the search", "FLOAT",
     false},
    {"--verification-grid", "verification_grid",
     "delay grid (s) on which the reported best must be stable over [0, tdm.required]", "FLOAT",
     false},
};
constexpr int kNumTunerFlags = sizeof(kTunerFlags) / sizeof(kTunerFlags[0]);

struct TuneOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string out;
  std::string resume;
  int threads = 0;
  CommonFlags f;
  std::string values[kNumTunerFlags];
  CLI::App* sub = nullptr;
};

std::string Duration(double s) {
  char buf[32];
  if (s < 120)
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  else if (s < 7200)
    std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else
    std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  return buf;
}

std::string ProgressLine(const char* what, const GenerationLog& g, int planned, double elapsed,
                         double eta) {
  const tuner::FitnessValue& f = g.best.f;
  const double margin =
      f.extras.size() > tuner::TuningProblem::kMargin ? f.extras[tuner::TuningProblem::kMargin] : 0;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%s gen %d/%d | evals %ld | best J %.6g | margin %s%.3f s (%s) | feasible %.0f%% | "
                "elapsed %s | ETA %s",
                what, g.generation, planned, g.evaluations, f.J, f.feasible() ? ">= " : "", margin,
                f.feasible() ? "feasible" : "infeasible", 100.0 * g.feasible_fraction,
                Duration(elapsed).c_str(), eta >= 0 ? Duration(eta).c_str() : "?");
  return buf;
}

std::string PlotScript(const std::string& csv, const std::string& png, const std::string& title) {
  std::ostringstream g;
  g << "set terminal pngcairo size 1200,800 font 'Sans,10'\n"
    << "set output " << GnuplotFile(png) << "\n"
    << "set datafile separator ','\n"
    << "set grid\nset multiplot layout 2,1 title " << GnuplotString(title) << "\n"
    << "set xlabel 'generation'\nset ylabel 'best J'\nset key top right\n"
    << "plot " << GnuplotFile(csv) << " using 'generation':(column('best_feasible') > 0 ? "
    << "column('best_J') : 1/0) with linespoints lw 2 pt 7 ps 0.6 lc 'blue' "
    << "title 'best J (feasible)', '' using 'generation':(column('best_feasible') > 0 ? 1/0 : "
    << "column('best_J')) with points pt 6 lc 'red' title 'best J (infeasible)'\n"
    << "set ylabel 'fraction / s'\nset yrange [0:*]\nset offsets 0, 0, graph 0.05, 0\nset key "
       "bottom right\n"
    << "plot " << GnuplotFile(csv)
    << " using 'generation':'feasible_fraction' with linespoints lw 1.5 "
    << "pt 7 ps 0.5 lc 'dark-green' title 'feasible fraction of the population', '' using "
    << "'generation':'best_violation' with lines lw 1.5 lc 'red' title 'violation of the best "
       "(s)'\n"
    << "unset multiplot\n";
  return g.str();
}

int Run(const TuneOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  auto now_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  };
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0 (0: all cores)");

  Json config;
  std::optional<GaState> resume;
  std::optional<tuner::CheckpointWriter> writer;  // of the checkpoint resumed from
  std::string controller = o.controller;
  double elapsed_before = 0.0;
  const bool resuming = !o.resume.empty();
  if (resuming) {
    // The checkpoint fixes the problem and the algorithm; only stopping rules may change.
    for (const char* f : {"--config", "--set", "--controller", "--out"})
      RequireThat(o.sub->count(f) == 0, f,
                  std::string(f) + " cannot be combined with --resume (the checkpoint fixes it)");
    for (int i = 0; i < kNumTunerFlags; ++i)
      RequireThat(kTunerFlags[i].allowed_on_resume || o.sub->count(kTunerFlags[i].flag) == 0,
                  kTunerFlags[i].flag,
                  std::string(kTunerFlags[i].flag) +
                      " cannot be combined with --resume (only --max-generations, "
                      "--max-stall-generations, --max-evaluations, --max-time and --threads can)");
    const std::string path = (fs::path(o.resume) / "checkpoint.json").string();
    RequireThat(fs::exists(path), "--resume", "no checkpoint.json in \"" + o.resume + "\"");
    // At most kMaxInputFileBytes (a checkpoint.json that is /dev/zero or a FIFO is refused,
    // not read forever); then refused (ConfigError, exit 2) unless undamaged and consistent.
    tuner::ResumePoint cp = tuner::ReadCheckpoint(ReadInputFile(path, "--resume"), path);
    config = std::move(cp.config);
    controller = Name(cp.kind);
    elapsed_before = cp.state.elapsed_s;
    resume = std::move(cp.state);
    writer = std::move(cp.writer);
    if (const std::string w = writer->OtherCommitWarning(); !w.empty())
      if (!mpi::IsWorker()) std::cerr << "adaptune tune: warning: " << w << "\n";
  } else {
    config = ReadJsonFile(ConfigPath(o.c));
    for (const auto& s : o.c.sets) ApplyOverride(&config, s);
  }
  // An error in a value a flag set names the flag as well as the config field.
  std::vector<FlagField> given;
  for (int i = 0; i < kNumTunerFlags; ++i)
    if (o.sub->count(kTunerFlags[i].flag))
      given.push_back(
          {kTunerFlags[i].flag, std::string("tuner.") + kTunerFlags[i].key, o.values[i]});
  const auto parse = [&] {
    try {
      for (const FlagField& f : given) ApplyOverride(&config, f.field + "=" + f.value);
      CaseConfig parsed = ParseConfig(config);
      tuner::CheckTunerOptions(parsed, tuner::ReadTunerOptions(parsed.tuner));  // and the Tuning
      return parsed;
    } catch (const ConfigError& e) {
      RethrowNamingFlag(e, given);
    }
  };
  const CaseConfig cfg = parse();
  const ControllerKind kind = ParseController(controller);
  std::string tunable;
  for (ControllerKind k : TunableControllers())
    tunable += (tunable.empty() ? "" : ", ") + std::string(Name(k));
  const auto list = TunableControllers();
  RequireThat(std::find(list.begin(), list.end(), kind) != list.end(), "--controller",
              "--controller = \"" + controller + "\" violates --controller in {" + tunable + "}");
  OutputDir out(resuming ? o.resume : o.out);

  // The evaluator's own arena bounds the search; the summary (verification, margins) runs in
  // an arena of the same size. No process-wide limit.
  const int threads = o.threads > 0 ? o.threads : oneapi::tbb::this_task_arena::max_concurrency();
  oneapi::tbb::task_arena arena(threads);
  // Under mpirun, rank 0 hands each batch's points to the other ranks (app/mpi.h).
  const Tuning tuning(cfg, kind, threads, mpi::Distributor());
  if (resume)
    tuner::CheckResumable(*resume, tuning, (fs::path(o.resume) / "checkpoint.json").string());
  if (mpi::IsWorker())
    return mpi::Serve([&](const std::string& item) {
      return arena.execute([&] {
        return tuner::EncodeFitness(tuner::SafeFitness(tuning.problem(), tuner::DecodeGenes(item)));
      });
    });
  out.Create();

  const std::string what =
      std::string("[tune ") + Name(kind) + " " + tuner::Name(tuning.options().algorithm) + "]";
  const int planned = tuning.PlannedGenerations();
  const long planned_evals = tuning.PlannedEvaluations();
  const long first_evals = resume ? resume->evaluations : 0;
  const double t_run = now_s();
  auto progress = [&](const std::vector<GenerationLog>& log, const GaState* state) {
    if (state) {
      Json cp = tuning.Checkpoint(*state);
      cp["timing"] = {{"elapsed_s", state->elapsed_s}};
      out.WriteJson("checkpoint.json", tuner::SealCheckpoint(std::move(cp)));
    }
    out.WriteText("history.csv", tuning.HistoryCsv(log));
    if (o.f.quiet) return;
    const GenerationLog& g = log.back();
    const double run = now_s() - t_run;
    // At the rate of this invocation, up to the planned evaluations (a stall may end sooner).
    const long done = g.evaluations - first_evals;
    const double eta = done > 0 ? run / done * std::max(0L, planned_evals - g.evaluations) : -1.0;
    std::cerr << ProgressLine(what.c_str(), g, planned, elapsed_before + now_s(), eta) << "\n";
  };
  const tuner::TuneOutcome result = arena.execute([&] { return tuning.Run(resume, progress); });
  const double search_s = now_s() - t_run;
  const tuner::TuneSummary summary = arena.execute([&] { return tuning.Summarise(result); });

  Json res = tuning.Result(result, summary);
  res["provenance"] = Provenance(cfg);
  res["timing"] = {
      {"search_s", search_s},
      {"elapsed_total_s", elapsed_before + now_s()},
      {"resumed", resuming},
      {"resumed_from", writer ? ToJson(*writer) : Json(nullptr)},
      {"threads", threads},
      {"ranks", mpi::Size()},
      {"evaluations_per_s",
       search_s > 0 ? (result.evaluations - (resume ? resume->evaluations : 0)) / search_s : 0.0},
      {"evaluations_reused", result.ga ? result.ga->reused : 0L}};
  StampResult(&res, formats::kTuneResult, now_s());
  out.WriteText("history.csv", tuning.HistoryCsv(result.log));
  if (result.ga) {
    Json cp = tuning.Checkpoint(*result.ga);
    cp["timing"] = {{"elapsed_s", elapsed_before + now_s()}};
    out.WriteJson("checkpoint.json", tuner::SealCheckpoint(std::move(cp)));
  }
  Json tuned = tuning.TunedConfig(summary.best);
  out.WriteJson("tuned.json", tuned);
  out.WriteJson("result.json", res);
  const bool plot = WillPlot(o.f.plot, "tune");
  if (plot) {
    const std::string png = out.Path("convergence.png");
    RunGnuplot(PlotScript(out.Path("history.csv"), png + ".tmp",
                          std::string(Name(kind)) + " " + tuner::Name(tuning.options().algorithm) +
                              ": convergence"),
               out.dir(), {png});
  }

  const Json& b = res["best"];
  const tuner::Verification& v = summary.verification;
  if (!v.passed)
    std::cerr << "adaptune tune: warning: no candidate of the final population is stable at "
                 "every delay of the "
              << Sig(v.grid_s, 6) << " s grid over [0, " << Sig(cfg.tdm.required, 6) << "] s ("
              << v.candidates_tried
              << " tried); the reported best is the search's and FAILED verification\n";
  else if (v.screening_failures > 0)
    std::cerr << "adaptune tune: note: " << v.screening_failures
              << " better-ranked candidate(s) passed the screen but not the " << Sig(v.grid_s, 6)
              << " s grid; reporting rank " << v.candidates_tried - 1 << "\n";
  for (const auto& a : summary.at_bound)
    std::cerr << "adaptune tune: warning: tuned gain on its bound: " << a << "\n";
  std::cout << Name(kind) << " " << tuner::Name(tuning.options().algorithm) << ": "
            << result.stop_reason << " after " << result.evaluations << " evaluations; best J "
            << b["J"].dump() << " (linf " << b["terms"]["linf"].dump() << ", rms "
            << b["terms"]["rms"].dump() << ", control " << b["terms"]["control"].dump()
            << "), time-delay margin " << b["time_delay_margin_s"].dump() << " s, HQ delay margin "
            << b["hq_delay_margin_s"].dump() << ", verification "
            << (v.passed ? "passed" : "FAILED") << " (" << v.candidates_tried << " tried, "
            << v.runs << " runs), " << (b["feasible"].get<bool>() ? "feasible" : "INFEASIBLE")
            << "; parameters " << b["parameters"].dump() << "; config gains J "
            << res["config_gains"]["J"].dump()
            << (res["config_gains"]["feasible"].get<bool>() ? " (feasible)" : " (infeasible)")
            << "\nwrote " << out.Path("result.json") << ", " << out.Path("history.csv") << ", "
            << out.Path("tuned.json") << (result.ga ? ", " + out.Path("checkpoint.json") : "")
            << (plot ? ", " + out.Path("convergence.png") : "") << " in " << Duration(now_s())
            << "\n";
  // No feasible point, or a best that failed the verification grid: the files are written
  // (to inspect), the exit code says the tuning did not deliver (MATLAB ga's exitflag < 0).
  if (!v.passed || !b["feasible"].get<bool>()) return kExitInfeasible;
  return 0;
}

}  // namespace

void RegisterTune(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<TuneOptions>();
  CLI::App* sub = app.add_subcommand(
      "tune",
      "tune the adaptive gains (GA, ISRES or GA + COBYLA) under the delay-margin constraint");
  o->sub = sub;
  AddCaseOptions(sub, &o->c);
  std::string tunable;
  for (ControllerKind k : TunableControllers())
    tunable += (tunable.empty() ? "" : ", ") + std::string(Name(k));
  sub->add_option("--controller", o->controller, "a controller with tunable gains: " + tunable)
      ->capture_default_str();
  sub->add_option("--out", o->out,
                  "REQUIRED unless --resume: output directory (result.json, history.csv, "
                  "tuned.json, checkpoint.json)")
      ->type_name("DIR");
  sub->add_option("--resume", o->resume,
                  "continue the run whose checkpoint.json is in DIR (writes there)")
      ->type_name("DIR");
  sub->add_option("--threads", o->threads,
                  "evaluation threads (0: all cores); results do not "
                  "depend on it")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  AddCommonFlags(sub, &o->f, false, "convergence.png from history.csv", "progress lines");
  // Each flag's default is the config's tuner.<key>; --help shows the default case's.
  Json defaults;
  try {
    defaults = ReadJsonFile(DefaultConfigPath()).at("tuner");
  } catch (const std::exception&) {
  }
  for (int i = 0; i < kNumTunerFlags; ++i) {
    CLI::Option* opt =
        sub->add_option(kTunerFlags[i].flag, o->values[i],
                        std::string(kTunerFlags[i].help) + " (default: the config's tuner." +
                            kTunerFlags[i].key + ")");
    opt->type_name(kTunerFlags[i].type);
    if (defaults.is_object() && defaults.contains(kTunerFlags[i].key)) {
      const Json& d = defaults.at(kTunerFlags[i].key);
      opt->default_str(d.is_string() ? d.get<std::string>() : d.dump());
    }
  }
  sub->callback([o, exit_code] {
    *exit_code = Guarded([o] {
      RequireThat(!o->out.empty() || !o->resume.empty(), "--out",
                  "an output directory is required (--out DIR, or --resume DIR)");
      return Run(*o);
    });
  });
}

}  // namespace adaptune::cli
