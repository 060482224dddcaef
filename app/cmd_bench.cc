// adaptune bench: wall time of the simulation kernels, one JSON line per call.
#include <oneapi/tbb/task_arena.h>

#include <chrono>
#include <iostream>
#include <stdexcept>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/simulator.h"
#include "app/common.h"

namespace adaptune::cli {
namespace {

struct BenchOptions {
  CaseOptions c;
  std::string controller = "mrac";
  std::string what = "sim";
  int runs = 20;
  int threads = 1;
  int batch = 1;
  std::string kernel = "best";
  CommonFlags f;
};

int Run(const BenchOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  const ControllerKind kind = ParseController(o.controller);
  Require(o.runs >= 1, "--runs", o.runs, "--runs >= 1");
  Require(o.threads >= 1, "--threads", o.threads, "--threads >= 1");
  RequireThat(o.what == "sim" || o.what == "cost" || o.what == "tdm_check" || o.what == "tdm",
              "--what", "must be one of sim, cost, tdm_check, tdm");
  RequireThat(o.batch == 1 || o.batch == 2 || o.batch == 4 || o.batch == 8, "--batch",
              "must be one of 1, 2, 4, 8 (got " + std::to_string(o.batch) + ")");
  RequireThat(o.batch == 1 || o.what == "sim", "--batch",
              "lanes other than 1 need --what sim (got --what " + o.what + ")");
  RequireThat(o.runs % o.batch == 0, "--runs",
              "must be a multiple of --batch (" + std::to_string(o.runs) + " runs, --batch " +
                  std::to_string(o.batch) + ")");
  RequireThat(o.kernel == "best" || o.kernel == "generic" || o.kernel == "avx512", "--kernel",
              "must be one of best, generic, avx512 (got " + o.kernel + ")");
  RequireThat(o.kernel == "best" || (o.what == "sim" && o.batch == 1), "--kernel",
              "an instruction set of the single-run kernel needs --what sim and --batch 1");
  const LanesIsa kernel_isa = o.kernel == "generic"  ? LanesIsa::kGeneric
                              : o.kernel == "avx512" ? LanesIsa::kAvx512
                                                     : LanesIsa::kBest;
  // ResolveKernelIsa's rules, and its message, under the flag's name; resolved once, for the
  // runs and the line.
  LanesIsa resolved_isa = LanesIsa::kGeneric;
  try {
    resolved_isa = ResolveKernelIsa(kernel_isa);
  } catch (const std::invalid_argument& e) {
    RequireThat(false, "--kernel", o.kernel + " is not available here (" + e.what() + ")");
  }
  const int steps = StepsFor(cfg.sim.horizon, cfg.sim.dt);
  const std::vector<double> r = cfg.command.Sample(cfg.sim.dt, steps);
  const DesiredResponse des = RequireDesired(cfg, r);
  const ClosedLoop loop(cfg, kind);
  SimOptions opt = OptionsFor(cfg, Record::kCost);
  opt.kernel_isa = kernel_isa;

  // --batch B: B lanes of this loop in the batched lockstep kernel per call, the call repeated
  // runs / B times; seconds_per_run is per run-equivalent (one lane's run).
  const std::vector<const ClosedLoop*> lanes(o.batch, &loop);
  double checksum = 0.0;
  int sims = 0;
  auto once = [&] {
    if (o.what == "sim" && o.batch > 1) {
      for (const SimulationResult& res : SimulateBatch(lanes, r, opt, o.batch))
        checksum += res.final_signals.nz;
      sims += o.batch;
    } else if (o.what == "sim") {
      checksum += Simulate(loop, r, opt).final_signals.nz;
      ++sims;
    } else if (o.what == "cost") {
      checksum += TuningCost(cfg, kind, des).J;
      ++sims;
    } else if (o.what == "tdm_check") {
      const TdmCheck c = CheckDelayMargin(cfg, kind, cfg.tdm.required);
      checksum += c.margin_s;
      sims += static_cast<int>(c.tried.size());
    } else {
      const TdmResult t = TimeDelayMargin(cfg, kind);
      checksum += t.margin_s;
      sims += t.simulations();
    }
  };
  // The margin searches run their delays as tasks; the arena bounds them to --threads.
  oneapi::tbb::task_arena arena(o.threads);
  double s = 0.0;
  arena.execute([&] {
    once();  // warm-up
    sims = 0;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < o.runs / o.batch; ++i) once();
    s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  Json line = {
      {"controller", Name(kind)},
      {"what", o.what},
      {"runs", o.runs},
      {"threads", o.threads},
      {"batch", o.batch},
      {"lanes", LanesFor(o.batch, BestLanesIsa())},
      {"kernel", resolved_isa == LanesIsa::kAvx512 ? "avx512" : "generic"},
      {"seconds_per_run", s / o.runs},
      {"simulations_per_run", static_cast<double>(sims) / o.runs},
      {"steps_per_simulation",
       o.what == "sim" || o.what == "cost" ? steps : StepsFor(cfg.tdm.horizon, cfg.sim.dt)},
      {"checksum", checksum}};
  std::cout << line.dump() << std::endl;
  return 0;
}

}  // namespace

void RegisterBench(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<BenchOptions>();
  CLI::App* sub = app.add_subcommand(
      "bench", "time the 25 s tuning scenario (or the margin search) in one process");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--controller", o->controller, "one of " + ControllerNames())
      ->capture_default_str();
  sub->add_option("--what", o->what, "sim, cost, tdm_check or tdm")->capture_default_str();
  sub->add_option("--runs", o->runs, "timed repetitions")
      ->check(IntegerIn(1, 10000000))
      ->capture_default_str();
  sub->add_option("--batch", o->batch,
                  "lanes of the batched lockstep kernel (1, 2, 4 or 8; 1: the single-run kernel); "
                  "--runs counts run-equivalents and must be a multiple")
      ->capture_default_str();
  sub->add_option("--kernel", o->kernel,
                  std::string("instruction set of the single-run kernel: best (AVX-512 where "
                              "the CPU has ") +
                      kAvx512Features + "), generic (x86-64's) or avx512; the same bits with each")
      ->capture_default_str();
  sub->add_option("--threads", o->threads,
                  "threads for the margin searches' delayed runs (sim and cost use one)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  AddCommonFlags(sub, &o->f, false, "", "");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return Run(*o); }); });
}

}  // namespace adaptune::cli
