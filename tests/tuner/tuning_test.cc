// The tuning problem and short tunings on the paper case (configs/paper.json), in-process and
// through `adaptune tune`. ADAPTUNE_PROFILE=ci (the default) keeps the runs small; the full
// profile runs larger ones with the same assertions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/tune.h"
#include "tests/test_util.h"

namespace adaptune::tuner {
namespace {

using testing::PaperCase;
using testing::PaperConfigPath;
using testing::ReadText;

namespace fs = std::filesystem;

bool FullProfile() {
  const char* p = std::getenv("ADAPTUNE_PROFILE");
  return p && std::string(p) == "full";
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

TEST(TunerOptions, PaperDefaults) {
  const TunerOptions o = ReadTunerOptions(PaperCase().tuner);
  EXPECT_EQ(o.algorithm, Algorithm::kGa);
  EXPECT_EQ(o.ga.population, 50);
  EXPECT_EQ(o.ga.max_generations, 60);
  ASSERT_EQ(o.genes(ControllerKind::kMrac).size(), 4u);
  ASSERT_EQ(o.genes(ControllerKind::kL1).size(), 5u);
  EXPECT_EQ(o.genes(ControllerKind::kL1)[4].path, "l1.k");
  EXPECT_TRUE(o.genes(ControllerKind::kL1)[4].log);
  EXPECT_EQ(o.genes(ControllerKind::kL1)[4].lower, 1.0);
  EXPECT_EQ(o.genes(ControllerKind::kL1)[4].upper, 300.0);
  EXPECT_EQ(o.genes(ControllerKind::kMrac)[0].lower, 1e-9);
  EXPECT_EQ(o.genes(ControllerKind::kMrac)[3].upper, 1e1);
}

TEST(TunerOptions, BadValuesNameTheField) {
  auto err = [](const std::string& set) {
    return ErrorOf([&] { ReadTunerOptions(PaperCase({set}).tuner); });
  };
  EXPECT_EQ(err("tuner.population=3"), "tuner.population = 3 violates tuner.population >= 4");
  EXPECT_EQ(err("tuner.algorithm=pso"),
            "tuner.algorithm = \"pso\" violates tuner.algorithm in {ga, isres, ga+cobyla}");
  EXPECT_EQ(err("tuner.crossover=onepoint"),
            "tuner.crossover = \"onepoint\" violates tuner.crossover in {sbx, scattered, "
            "heuristic}");
  EXPECT_EQ(err("tuner.seed=-1"), "tuner.seed: expected an integer in [0, 2^53], got -1");
  EXPECT_EQ(err("tuner.max_generations=2.5"),
            "tuner.max_generations: expected an integer, got 2.5");
  EXPECT_EQ(err("tuner.genes.mrac[1].path=mrac.sigma"),
            "tuner.genes.mrac[1].path: \"mrac.sigma\" violates tuner.genes.mrac[1].path in "
            "{mrac.gamma[0], mrac.gamma[1], mrac.gamma[2], mrac.gamma_lambda}");
  EXPECT_EQ(err("tuner.genes.l1[0].path=l1.k"),
            "tuner.genes.l1[4].path: \"l1.k\" is tuned by another gene");
  EXPECT_EQ(err("tuner.genes.l1[4].lower=0"),
            "tuner.genes.l1[4].lower = 0 violates tuner.genes.l1[4].lower > 0 (scale is log)");
  EXPECT_EQ(err("tuner.genes.mrac[2].upper=1e-12"),
            "tuner.genes.mrac[2].lower = 1e-09 violates tuner.genes.mrac[2].lower < "
            "tuner.genes.mrac[2].upper (= 1e-12)");
  EXPECT_EQ(
      err("tuner.genes.l1[3].scale=cubic"),
      "tuner.genes.l1[3].scale = \"cubic\" violates tuner.genes.l1[3].scale in {log, linear}");
  {
    Json j = PaperCase().resolved;
    j["tuner"]["max_evaluations"] = 100;
    j["tuner"]["algorithm"] = "ga+cobyla";
    EXPECT_EQ(ErrorOf([&] { ReadTunerOptions(j["tuner"]); }),
              "tuner.polish_evaluations = 200 violates tuner.polish_evaluations + "
              "tuner.population <= tuner.max_evaluations (= 100)");
    j = PaperCase().resolved;
    j["tuner"]["populaton"] = 20;
    EXPECT_EQ(ErrorOf([&] { ReadTunerOptions(j["tuner"]); }), "tuner.populaton: unknown key");
  }
  // The config's own gains must lie in the bounds when they seed the population.
  EXPECT_EQ(
      ErrorOf([] { Tuning(PaperCase({"mrac.gamma=[1e-6,1e-6,1e-12]"}), ControllerKind::kMrac); }),
      "tuner.genes.mrac: gene G_eI: mrac.gamma[2] = 1e-12 lies outside [1e-09, 0.001]; widen "
      "the bounds or set tuner.initial_from_config = false");
  EXPECT_EQ(ErrorOf([] { Tuning(PaperCase(), ControllerKind::kBaseline); }),
            "--controller: baseline has no tunable gains");
}

TEST(TuningProblem, GenesMapToTheConfigFields) {
  const CaseConfig cfg = PaperCase();
  const TunerOptions o = ReadTunerOptions(cfg.tuner);
  const TuningProblem p(cfg, ControllerKind::kL1, o.genes(ControllerKind::kL1));
  const Bounds b = p.Bounds();
  ASSERT_EQ(b.size(), 5);
  EXPECT_DOUBLE_EQ(b.lower[0], -9.0);
  EXPECT_DOUBLE_EQ(b.upper[3], 1.0);
  EXPECT_DOUBLE_EQ(b.upper[4], std::log10(300.0));
  const Genes g = {-6.0, -5.5, -7.0, -1.0, std::log10(22.6)};
  const CaseConfig c = p.Apply(g);
  EXPECT_NEAR(testing::L1Of(c).adapt.gamma[0], 1e-6, 1e-21);
  EXPECT_NEAR(testing::L1Of(c).adapt.gamma[1], std::pow(10.0, -5.5), 1e-21);
  EXPECT_NEAR(testing::L1Of(c).adapt.gamma_lambda, 0.1, 1e-16);
  EXPECT_NEAR(testing::L1Of(c).k, 22.6, 1e-12);
  EXPECT_EQ(testing::MracOf(c).gamma, testing::MracOf(cfg).gamma);  // MRAC untouched
  // Genes at their bounds decode to the bounds exactly (10^log10(300) is 300.0000000000001).
  EXPECT_EQ(p.Decode(b.upper)[4], 300.0);
  EXPECT_EQ(p.Decode(b.lower)[0], 1e-9);
  EXPECT_EQ(p.Decode(p.ConfigGenes())[4], 20.0);
  // tuned.json: the full config with the gains written in parses and reads them back.
  const CaseConfig back = ParseConfig(p.TunedConfig(cfg.resolved, g));
  EXPECT_EQ(testing::L1Of(back).adapt.gamma, testing::L1Of(c).adapt.gamma);
  EXPECT_EQ(testing::L1Of(back).k, testing::L1Of(c).k);
  // A gene with tune = false keeps the config value and leaves the search space.
  TunerOptions fixed = o;
  fixed.genes_by_id[ControllerKind::kL1.id()][4].tune = false;
  const TuningProblem q(cfg, ControllerKind::kL1, fixed.genes_by_id[ControllerKind::kL1.id()]);
  EXPECT_EQ(q.Bounds().size(), 4);
  EXPECT_EQ(testing::L1Of(q.Apply({-6, -6, -6, -2})).k, testing::L1Of(cfg).k);
}

TEST(TuningProblem, DefaultGainsScoredOnTheScreeningScan) {
  // Case version 2: with sigma_theta = 1e6 the default L1 keeps 0.328 s of margin and the
  // default MRAC only 0.264 s (time_delay_margin_test.cc). The search screens on a 0.05 s scan:
  // 7 runs for a loop that is stable up to 0.3 s, and a bisection to 2 ms for one that is not.
  const CaseConfig cfg = PaperCase();
  const TunerOptions o = ReadTunerOptions(cfg.tuner);
  EXPECT_EQ(o.screen_scan_step, 0.05);
  EXPECT_EQ(o.verification_grid, 0.002);
  const TuningProblem l1(cfg, ControllerKind::kL1, o.genes(ControllerKind::kL1),
                         o.screen_scan_step);
  const FitnessValue f = l1.Fitness(l1.ConfigGenes());
  EXPECT_TRUE(f.error.empty());
  EXPECT_TRUE(f.feasible());
  EXPECT_EQ(f.violation, 0.0);
  EXPECT_EQ(f.extras[TuningProblem::kMargin], 0.3);      // the check stops at the requirement
  EXPECT_EQ(f.extras[TuningProblem::kMarginRuns], 7.0);  // tau = 0, 0.05, ..., 0.3
  EXPECT_NEAR(f.J, f.extras[0] + f.extras[1] + f.extras[2], 1e-12);
  EXPECT_EQ(f.J, TuningCost(l1.Apply(l1.ConfigGenes()), ControllerKind::kL1).J);
  // Better than the baseline with the pitch break (0.447 + 0.178 + 0.194).
  EXPECT_LT(f.J, 0.819);
  const TuningProblem mrac(cfg, ControllerKind::kMrac, o.genes(ControllerKind::kMrac),
                           o.screen_scan_step);
  const FitnessValue m = mrac.Fitness(mrac.ConfigGenes());
  EXPECT_FALSE(m.feasible());
  EXPECT_NEAR(m.extras[TuningProblem::kMargin], 0.264, 0.003);
  EXPECT_NEAR(m.violation, 0.3 - m.extras[TuningProblem::kMargin], 1e-15);
  EXPECT_EQ(m.extras[TuningProblem::kMarginRuns], 7.0 + 5.0);  // scan to 0.3, 5 bisections
  EXPECT_EQ(mrac.screen_scan_step(), 0.05);
  // Without a screening step the case's own 0.01 s scan is used.
  EXPECT_EQ(
      TuningProblem(cfg, ControllerKind::kL1, o.genes(ControllerKind::kL1)).screen_scan_step(),
      0.01);
}

// A generation evaluated as one batch (the individuals' runs side by side in the batched
// kernel's lanes, CheckDelayMargins) scores every individual exactly as Fitness does: feasible
// and infeasible ones, a diverging one, through BatchEvaluator with 1 and 2 threads.
TEST(TuningProblem, BatchFitnessIsFitnessBitForBit) {
  const std::uint64_t fallbacks = BatchFallbacks();
  const CaseConfig cfg =
      PaperCase({"sim.divergence_nz=20", "mrac.sigma_theta=0.01", "l1.sigma_theta=0.01"});
  const TunerOptions o = ReadTunerOptions(cfg.tuner);
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const TuningProblem p(cfg, kind, o.genes(kind), o.screen_scan_step);
    ASSERT_TRUE(p.HasBatchFitness());
    // More points than BatchGroupSize(), so that the generation is cut into groups.
    std::vector<Genes> points = {p.ConfigGenes()};
    for (double g : {-3.0, -5.0, -5.5, -6.5, -7.0, -4.0, -6.0, -7.5, -8.0}) {
      Genes x = p.ConfigGenes();
      for (int i = 0; i < 3; ++i) x[i] = g;
      points.push_back(x);
      x[3] = -1.0;  // another gamma_lambda
      if (g > -6.0) points.push_back(x);
    }
    // BatchGroupSize() is 24 on an AVX-512 CPU: the same points at a smaller gamma_lambda.
    for (size_t k = 0; points.size() <= BatchGroupSize() + 2; ++k) {
      Genes x = points[k];
      x[3] -= 0.25;
      points.push_back(x);
    }
    ASSERT_GT(points.size(), BatchGroupSize());
    std::vector<FitnessValue> one;
    int feasible = 0, diverged = 0;
    for (const Genes& x : points) {
      one.push_back(SafeFitness(p, x));
      feasible += one.back().feasible();
      diverged += one.back().extras[TuningProblem::kDiverged] == 1.0;
    }
    EXPECT_GE(feasible, 1);
    EXPECT_LT(feasible, static_cast<int>(points.size()));
    if (kind == ControllerKind::kMrac) {
      EXPECT_GE(diverged, 1);  // Gamma = 1e-3 at 20 g
    }
    EXPECT_EQ(p.BatchFitness(points), one);
    for (int threads : {1, 2}) EXPECT_EQ(BatchEvaluator(threads)(p, points), one) << threads;
  }
  EXPECT_EQ(BatchFallbacks(), fallbacks);  // the batched path did the work
}

TEST(TuningProblem, GainsOnTheirBoundsAreNamed) {
  const CaseConfig cfg = PaperCase();
  const TunerOptions o = ReadTunerOptions(cfg.tuner);
  const TuningProblem p(cfg, ControllerKind::kL1, o.genes(ControllerKind::kL1));
  const Bounds b = p.Bounds();
  EXPECT_EQ(p.AtBound({-6.0, -6.0, -6.0, -2.0, 1.3}), std::vector<std::string>{});
  EXPECT_EQ(p.AtBound({b.lower[0], -6.0, b.upper[2], -2.0, b.upper[4]}),
            (std::vector<std::string>{"G_nz lower", "G_eI upper", "k upper"}));
  // Within 0.5 % of the gene range (0.03 decades of the 6 decades of Gamma): on the bound.
  EXPECT_EQ(p.AtBound({-8.98, -6.0, -6.0, -2.0, 1.3}), std::vector<std::string>{"G_nz lower"});
  EXPECT_EQ(p.AtBound({-8.9, -6.0, -6.0, -2.0, 1.3}), std::vector<std::string>{});
}

TEST(TuningProblem, DivergingIndividualIsRankedNotFatal) {
  // MRAC with Gamma = 1e-3 I and the version-1 sigma (inert leakage) peaks near 29 g on the
  // tuning command (J about 469 with the paper's 50 g divergence limit); with the limit at 20 g
  // the same run ends as diverged. Fitness returns a finite penalty graded by survival and a
  // violation, so the GA ranks it below the default gains, and nothing throws.
  const CaseConfig cfg = PaperCase({"sim.divergence_nz=20", "mrac.sigma_theta=0.01"});
  const TunerOptions o = ReadTunerOptions(cfg.tuner);
  const TuningProblem p(cfg, ControllerKind::kMrac, o.genes(ControllerKind::kMrac));
  const FitnessValue f = SafeFitness(p, {-3.0, -3.0, -3.0, -2.0});
  EXPECT_TRUE(f.error.empty());
  EXPECT_EQ(f.extras[TuningProblem::kDiverged], 1.0);
  EXPECT_GE(f.J, cfg.cost.diverged_penalty);
  EXPECT_TRUE(std::isfinite(f.J));
  EXPECT_FALSE(f.feasible());
  EXPECT_LT(f.J, 2.0 * cfg.cost.diverged_penalty);
  EXPECT_NEAR(f.violation, 0.3 - f.extras[TuningProblem::kMargin], 1e-15);
  const FitnessValue d = p.Fitness(p.ConfigGenes());
  EXPECT_EQ(d.extras[TuningProblem::kDiverged], 0.0);
  EXPECT_TRUE(DebBetter(d, f));
}

// A short tuning on the paper case: small population and few generations in the CI profile.
CaseConfig ShortRun(int population, int generations, int seed) {
  return PaperCase({"tuner.population=" + std::to_string(population),
                    "tuner.max_generations=" + std::to_string(generations),
                    "tuner.seed=" + std::to_string(seed)});
}

TEST(ShortTuning, L1EndsFeasibleBelowTheDefaultGains) {
  const int P = FullProfile() ? 30 : 12, G = FullProfile() ? 10 : 4;
  const Tuning t(ShortRun(P, G, 3), ControllerKind::kL1, 2);
  const TuneOutcome out = t.Run();
  const TuneSummary s = t.Summarise(out);
  EXPECT_TRUE(s.config_gains.f.feasible());
  EXPECT_TRUE(s.best.f.feasible());
  EXPECT_TRUE(s.verification.passed);
  EXPECT_LT(s.best.f.J, s.config_gains.f.J) << "no improvement on the default gains";
  ASSERT_TRUE(s.margin.margin_s >= 0.3) << "full margin " << s.margin.margin_s;
  const Json r = t.Result(out, s);
  EXPECT_TRUE(r["best"]["feasible"].get<bool>());
  EXPECT_EQ(r["best"]["parameters"].size(), 5u);
  EXPECT_EQ(r["evaluations"].get<long>(), P + G * (P - t.ga_options().elite_count()));
  std::cout << "L1 short tuning: J " << out.best.f.J << " vs default " << s.config_gains.f.J
            << ", margin " << s.margin.margin_s << " s, parameters " << r["best"]["parameters"]
            << "\n";
}

TEST(ShortTuning, MracReturnsItsBestByDebsRulesAndStatesFeasibility) {
  const int P = FullProfile() ? 30 : 10, G = FullProfile() ? 8 : 2;
  // Without the config's gains in the population, so that feasibility is not given.
  CaseConfig cfg = ShortRun(P, G, 11);
  Json tuner = cfg.tuner;
  tuner["initial_from_config"] = false;
  cfg.tuner = tuner;
  const Tuning t(cfg, ControllerKind::kMrac, 2);
  const TuneOutcome out = t.Run();
  ASSERT_TRUE(out.ga.has_value());
  for (const auto& ind : out.ga->population)
    EXPECT_FALSE(DebBetter(ind.f, out.best.f)) << "a population member beats the returned best";
  for (const auto& row : out.log)
    EXPECT_FALSE(DebBetter(row.best.f, out.best.f)) << "generation " << row.generation;
  const TuneSummary s = t.Summarise(out);
  const Json r = t.Result(out, s);
  const bool feasible = r["best"]["feasible"].get<bool>();
  // The statement is the screen's, checked independently: the reported gains rerun on the
  // 0.05 s screening scan up to 0.3 s.
  CaseConfig best = cfg;
  t.problem().ApplyTo(&best, s.best.x);
  best.tdm.scan_step = 0.05;
  EXPECT_EQ(feasible, CheckDelayMargin(best, ControllerKind::kMrac, 0.3).satisfied);
  // A verified best is stable on the 2 ms grid, so the full 0.01 s search finds >= 0.3 s.
  EXPECT_EQ(r["verification"]["passed"].get<bool>(), s.verification.passed);
  if (s.verification.passed) {
    EXPECT_TRUE(feasible);
    EXPECT_GE(s.margin.margin_s, 0.3) << "full margin " << s.margin.margin_s;
  }
  std::cout << "MRAC short tuning: " << (feasible ? "feasible" : "infeasible") << ", J "
            << out.best.f.J << ", margin " << s.margin.margin_s << " s\n";
}

TEST(ShortTuning, NloptAlternativesKeepTheEvaluationBudget) {
  // ISRES: a budget of 12 evaluations, two blocks of the population of 6. ga+cobyla: a budget
  // of 15; the GA may use 15 - 3 = 12 and stops at 6 + 1 * 5 = 11 (a second generation would
  // need 16); COBYLA gets the other 4.
  CaseConfig cfg = ShortRun(6, 60, 4);
  Json tuner = cfg.tuner;
  tuner["max_evaluations"] = 12;
  tuner["algorithm"] = "isres";
  cfg.tuner = tuner;
  const Tuning isres(cfg, ControllerKind::kMrac, 2);
  const TuneOutcome a = isres.Run();
  EXPECT_EQ(a.evaluations, 12);
  EXPECT_EQ(a.stop_reason, "max_evaluations");
  EXPECT_EQ(a.log.size(), 2u);
  EXPECT_FALSE(a.ga.has_value());
  for (const auto& row : a.log) EXPECT_FALSE(DebBetter(row.best.f, a.best.f));
  EXPECT_EQ(isres.Run().best, a.best) << "ISRES is seeded";

  tuner["algorithm"] = "ga+cobyla";
  tuner["polish_evaluations"] = 3;
  tuner["max_evaluations"] = 15;
  cfg.tuner = tuner;
  const Tuning gc(cfg, ControllerKind::kMrac, 2);
  const TuneOutcome b = gc.Run();
  EXPECT_EQ(b.evaluations, 15);
  EXPECT_EQ(b.ga->evaluations, 11);
  EXPECT_EQ(b.stop_reason, "ga: max_evaluations; cobyla: max_evaluations");
  const std::vector<int> order = RankOrder(b.ga->population);
  EXPECT_FALSE(DebBetter(b.ga->population[order[0]].f, b.best.f)) << "the polish lost the GA best";
}

// A progress callback that throws StopTuning ends the run at the generation it was called for:
// the GA returns that generation's state (the same as a run limited to it, bit for bit), ISRES
// the block's best, and the callback is not called again.
TEST(ShortTuning, ProgressCallbackStopsTheRun) {
  const Tuning ga(ShortRun(6, 60, 5), ControllerKind::kMrac, 2);
  int calls = 0;
  const TuneOutcome stopped = ga.Run(std::nullopt, [&](const auto& log, const GaState* state) {
    ++calls;
    ASSERT_NE(state, nullptr);
    if (log.back().generation == 1) throw StopTuning{};
  });
  EXPECT_EQ(calls, 2);  // generation 0 (the initial population) and 1
  EXPECT_EQ(stopped.generations, 1);
  EXPECT_EQ(stopped.stop_reason, kStoppedByCaller);
  ASSERT_TRUE(stopped.ga.has_value());
  const TuneOutcome limited = Tuning(ShortRun(6, 1, 5), ControllerKind::kMrac, 2).Run();
  EXPECT_EQ(stopped.best, limited.best);
  EXPECT_EQ(stopped.log, limited.log);
  EXPECT_EQ(stopped.ga->population, limited.ga->population);

  CaseConfig cfg = ShortRun(6, 60, 4);
  Json tuner = cfg.tuner;
  tuner["max_evaluations"] = 30;
  tuner["algorithm"] = "isres";
  cfg.tuner = tuner;
  calls = 0;
  const TuneOutcome isres =
      Tuning(cfg, ControllerKind::kMrac, 2).Run(std::nullopt, [&](const auto&, const GaState*) {
        ++calls;
        throw StopTuning{};
      });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(isres.evaluations, 6);
  EXPECT_EQ(isres.stop_reason, kStoppedByCaller);
}

// Case version 2, done-when: both tunings report a best verified on the 2 ms grid over
// [0, 0.3] s, and a 2 ms stability strip of the tuned config over [0, 0.3] s is stable
// everywhere. The full profile tunes at the paper's size (population 50, 60 generations, stall
// 15); the CI profile with population 8 for 3 generations. The strip is full size in both.
TEST(TunedBest, VerifiedAndStableOnATwoMillisecondStrip) {
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const CaseConfig cfg = FullProfile() ? PaperCase() : ShortRun(8, 3, 1);
    const Tuning t(cfg, kind, 2);
    const TuneOutcome out = t.Run();
    const TuneSummary s = t.Summarise(out);
    ASSERT_TRUE(s.verification.passed) << t.Result(out, s)["verification"].dump();
    EXPECT_EQ(s.verification.grid_s, 0.002);
    EXPECT_GE(s.verification.runs, 151);
    CaseConfig tuned = cfg;
    t.problem().ApplyTo(&tuned, s.best.x);
    const std::vector<DelayVerdict> strip = StabilityStrip(tuned, kind, DelayGrid(0.002, 151));
    ASSERT_EQ(strip.size(), 151u);
    EXPECT_EQ(strip.back().tau, 0.3);
    for (const auto& v : strip) EXPECT_TRUE(v.stable) << "unstable at " << v.tau;
    const Json r = t.Result(out, s);
    EXPECT_TRUE(r["best"]["at_bound"].is_array());
    EXPECT_TRUE(r["best"]["hq_delay_margin_s"].is_object());
    std::cout << Name(kind) << " tuned: J " << s.best.f.J << ", margin " << s.margin.margin_s
              << " s, verification " << r["verification"].dump() << ", at bound "
              << r["best"]["at_bound"].dump() << "\n";
  }
}

// --- the command line -------------------------------------------------------------------

struct Cli {
  int code;
  std::string err;
};

Cli RunCli(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const int rc = testing::RunShell("tune " + args + " > /dev/null 2> " + err.string());
  return {rc, ReadText(err)};
}

// A result or checkpoint without its wall-clock figures; a checkpoint's checksum covers its
// timing too, so it goes as well (after checking that it is the checkpoint's).
Json WithoutTiming(const fs::path& p) {
  Json j = Json::parse(ReadText(p));
  if (j.contains("checksum")) {
    EXPECT_EQ(j["checksum"], CheckpointChecksum(j)) << p;
    j.erase("checksum");
  }
  j.erase("timing");
  return j;
}

class TuneCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("adaptune_tune_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  std::string Common() const {
    return "--config " + PaperConfigPath() + " --controller l1 --population 6 --seed 9 --quiet";
  }
  fs::path dir_;
};

TEST_F(TuneCli, OneAndTwoThreadsGiveIdenticalFiles) {
  const fs::path a = dir_ / "t1", b = dir_ / "t2";
  ASSERT_EQ(RunCli(Common() + " --max-generations 2 --threads 1 --out " + a.string(), dir_).code,
            0);
  ASSERT_EQ(RunCli(Common() + " --max-generations 2 --threads 2 --out " + b.string(), dir_).code,
            0);
  const Json ra = WithoutTiming(a / "result.json"), rb = WithoutTiming(b / "result.json");
  EXPECT_EQ(ra.dump(), rb.dump());
  EXPECT_EQ(ReadText(a / "history.csv"), ReadText(b / "history.csv"));
  EXPECT_EQ(ReadText(a / "tuned.json"), ReadText(b / "tuned.json"));
  EXPECT_EQ(WithoutTiming(a / "checkpoint.json").dump(),
            WithoutTiming(b / "checkpoint.json").dump());
  EXPECT_EQ(Json::parse(ReadText(a / "result.json"))["timing"]["threads"], 1);
  EXPECT_EQ(Json::parse(ReadText(b / "result.json"))["timing"]["threads"], 2);
  // The keys other tools rely on.
  for (const char* k : {"evaluations", "stop_reason", "seed", "provenance", "verification"})
    EXPECT_TRUE(ra.contains(k)) << k;
  for (const char* k : {"parameters", "J", "terms", "time_delay_margin_s", "feasible",
                        "hq_delay_margin_s", "at_bound"})
    EXPECT_TRUE(ra["best"].contains(k)) << k;
  for (const char* k : {"grid_s", "runs", "passed", "candidates_tried"})
    EXPECT_TRUE(ra["verification"].contains(k)) << k;
  EXPECT_EQ(ra["evaluations"], 6 + 2 * 5);
  EXPECT_EQ(ra["stop_reason"], "max_generations");
  EXPECT_EQ(ra["seed"], 9);
  // history.csv: a header and one row per generation 0..2.
  const std::string h = ReadText(a / "history.csv");
  EXPECT_EQ(std::count(h.begin(), h.end(), '\n'), 4);
  // tuned.json is a config every subcommand accepts, with the best gains in it.
  const CaseConfig tuned = LoadConfig((a / "tuned.json").string());
  EXPECT_EQ(testing::L1Of(tuned).k, ra["best"]["parameters"]["k"].get<double>());
  EXPECT_EQ(testing::L1Of(tuned).adapt.gamma[0], ra["best"]["parameters"]["G_nz"].get<double>());
}

TEST_F(TuneCli, ResumeAfterGenerationKEqualsUninterrupted) {
  const fs::path full = dir_ / "full", part = dir_ / "part";
  ASSERT_EQ(RunCli(Common() + " --max-generations 3 --threads 2 --out " + full.string(), dir_).code,
            0);
  // "Killed" after generation 1: the run stops there and leaves its checkpoint.
  ASSERT_EQ(RunCli(Common() + " --max-generations 1 --threads 1 --out " + part.string(), dir_).code,
            0);
  const Json cp = Json::parse(ReadText(part / "checkpoint.json"));
  EXPECT_EQ(cp["state"]["generation"], 1);
  const Cli r = RunCli("--resume " + part.string() + " --max-generations 3 --threads 2", dir_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(WithoutTiming(part / "result.json").dump(), WithoutTiming(full / "result.json").dump());
  EXPECT_EQ(ReadText(part / "history.csv"), ReadText(full / "history.csv"));
  EXPECT_EQ(ReadText(part / "tuned.json"), ReadText(full / "tuned.json"));
  EXPECT_EQ(WithoutTiming(part / "checkpoint.json").dump(),
            WithoutTiming(full / "checkpoint.json").dump());
  // The checkpoint fixes the problem: other options are refused.
  const Cli bad = RunCli("--resume " + part.string() + " --population 8", dir_);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--population cannot be combined with --resume"), std::string::npos)
      << bad.err;
}

TEST_F(TuneCli, BadInputExitsTwoNamingTheFieldAndWritesNothing) {
  const fs::path out = dir_ / "never";
  Cli r = RunCli(Common() + " --mutation-probability 2 --out " + out.string(), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tuner.mutation_probability = 2 violates 0 <= tuner.mutation_probability "
                       "<= 1"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  r = RunCli("--config " + PaperConfigPath() + " --population many --out " + out.string(), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("tuner.population: expected a number, got a string"), std::string::npos)
      << r.err;
  r = RunCli("--config " + PaperConfigPath() + " --controller baseline --out " + out.string(),
             dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--controller"), std::string::npos) << r.err;
  r = RunCli(Common() + " --threads -1 --out " + out.string(), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--threads: -1 is not an integer in [0, 4096]"), std::string::npos) << r.err;
  r = RunCli("--resume " + (dir_ / "nothing").string(), dir_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no checkpoint.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace adaptune::tuner
