// The genetic algorithm on analytic problems: known optima (CEC 2006), determinism across
// thread counts, checkpoint/resume, failures ranked not fatal, zero generations, bad options.
#include "adaptune/tuner/ga.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "adaptune/tuner/cec2006.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/nlopt_algorithms.h"
#include "adaptune/tuner/rng.h"

namespace adaptune::tuner {
namespace {

std::string Dump(const GaState& s) { return StateToJson(s).dump(); }

GaState RunGa(const Problem& p, const GaOptions& o, int threads) {
  const Ga ga(o);
  const BatchEvaluator eval(threads);
  return ga.Evolve(p, ga.Initialize(p, eval), eval);
}

const Individual& Best(const GaState& s) { return s.population[RankOrder(s.population)[0]]; }

TEST(Rng, KnownSequenceAndState) {
  // The standard fixes mt19937_64: its 10000th output from the default seed 5489 is
  // 9981545732273789042, so Uniform01 of that draw is known exactly.
  Rng a(5489);
  for (int i = 0; i < 9999; ++i) a.Uniform01();
  EXPECT_EQ(a.Uniform01(), static_cast<double>(9981545732273789042ULL >> 11) * 0x1.0p-53);
  Rng b(7);
  for (int i = 0; i < 10; ++i) b.Below(13);
  Rng c(0);
  c.SetState(b.State());
  EXPECT_TRUE(b == c);
  EXPECT_EQ(b.Below(1000003), c.Below(1000003));
  EXPECT_THROW(c.SetState("not a state"), std::invalid_argument);
  // Below(n) covers [0, n) evenly: 60000 draws of 6 values, each within 5 % of 10000.
  int count[6] = {0};
  for (int i = 0; i < 60000; ++i) ++count[b.Below(6)];
  for (int k : count) EXPECT_NEAR(k, 10000, 500);
}

TEST(DebRules, Order) {
  FitnessValue feas{1.0, 0.0, {}, ""}, feas_better{0.5, 0.0, {}, ""};
  FitnessValue infeas{-100.0, 0.1, {}, ""}, infeas_worse{-200.0, 0.2, {}, ""}, failed;
  FitnessValue nan_j{NAN, 0.0, {}, ""};
  EXPECT_TRUE(DebBetter(feas_better, feas));
  EXPECT_TRUE(DebBetter(feas, infeas));          // feasible beats infeasible whatever J
  EXPECT_TRUE(DebBetter(infeas, infeas_worse));  // lower violation, not lower J
  EXPECT_TRUE(DebBetter(infeas_worse, failed));
  EXPECT_TRUE(DebBetter(feas, nan_j));
  EXPECT_FALSE(DebBetter(feas, feas));
}

struct CecCase {
  Cec2006Id id;
  int generations;
};

// Known optima: the GA must end feasible within 1e-3 relative of the CEC 2006 optimum with a
// population of 50, seed 1, heuristic crossover with crossover fraction 0.7, polynomial
// mutation and 200 generations (9450 evaluations). (Measured with seeds 1-6: within 1e-3 by
// generation 115 on g06, 31 on g08, 24 on g24; SBX stalls near g06's thin feasible tip.)
class Cec : public ::testing::TestWithParam<CecCase> {};

TEST_P(Cec, ReachesKnownOptimum) {
  const Cec2006 p(GetParam().id);
  GaOptions o;
  o.population = 50;
  o.max_generations = GetParam().generations;
  o.max_stall_generations = 0;
  o.seed = 1;
  o.crossover = CrossoverKind::kHeuristic;
  o.crossover_fraction = 0.7;
  const GaState s = RunGa(p, o, 1);
  const Individual& best = Best(s);
  EXPECT_TRUE(best.f.feasible()) << p.Name() << " violation " << best.f.violation;
  EXPECT_LE(std::abs(best.f.J - p.optimum()), 1e-3 * std::abs(p.optimum()))
      << p.Name() << ": J = " << best.f.J << " at (" << best.x[0] << ", " << best.x[1]
      << "), optimum " << p.optimum();
  EXPECT_EQ(s.evaluations, 50 + 47L * GetParam().generations);
  EXPECT_EQ(s.generation, GetParam().generations);
}

INSTANTIATE_TEST_SUITE_P(Cec2006, Cec,
                         ::testing::Values(CecCase{Cec2006Id::kG06, 200},
                                           CecCase{Cec2006Id::kG08, 200},
                                           CecCase{Cec2006Id::kG24, 200}),
                         [](const auto& info) {
                           return std::string(info.param.id == Cec2006Id::kG06   ? "g06"
                                              : info.param.id == Cec2006Id::kG08 ? "g08"
                                                                                 : "g24");
                         });

TEST(Cec2006, OptimaAreWhatTheSuiteStates) {
  for (auto id : {Cec2006Id::kG06, Cec2006Id::kG08, Cec2006Id::kG24}) {
    const Cec2006 p(id);
    const FitnessValue f = p.Fitness(p.optimum_point());
    EXPECT_NEAR(f.J, p.optimum(), 1e-9 * std::abs(p.optimum())) << p.Name();
    EXPECT_LT(f.violation, 1e-6) << p.Name();
  }
}

TEST(Ga, SameSeedSameResultWhateverTheThreads) {
  const Cec2006 p(Cec2006Id::kG24);
  GaOptions o;
  o.population = 20;
  o.max_generations = 15;
  o.seed = 42;
  const std::string one = Dump(RunGa(p, o, 1));
  EXPECT_EQ(one, Dump(RunGa(p, o, 2)));
  EXPECT_EQ(one, Dump(RunGa(p, o, 0)));
  EXPECT_EQ(one, Dump(RunGa(p, o, 1)));  // and the same log run after run
  o.seed = 43;
  EXPECT_NE(one, Dump(RunGa(p, o, 1)));
}

TEST(Ga, EveryOperatorIsDeterministic) {
  const Cec2006 p(Cec2006Id::kG08);
  for (auto c : {CrossoverKind::kSbx, CrossoverKind::kScattered, CrossoverKind::kHeuristic}) {
    for (auto m : {MutationKind::kPolynomial, MutationKind::kUniform}) {
      GaOptions o;
      o.population = 20;
      o.max_generations = 10;
      o.crossover = c;
      o.mutation = m;
      const GaState s = RunGa(p, o, 1);
      EXPECT_EQ(Dump(s), Dump(RunGa(p, o, 2))) << Name(c) << " " << Name(m);
      for (const auto& ind : s.population)
        for (int i = 0; i < 2; ++i) {
          EXPECT_GE(ind.x[i], p.Bounds().lower[i]);
          EXPECT_LE(ind.x[i], p.Bounds().upper[i]);
        }
    }
  }
}

// g24 that counts its evaluations (and throws for x0 > 2.5, as Holes): what the archive spares.
class Counted final : public Problem {
 public:
  FitnessValue Fitness(const Genes& x) const override {
    calls.fetch_add(1);
    if (x[0] > 2.5) throw std::runtime_error("simulated failure");
    return g24_.Fitness(x);
  }
  tuner::Bounds Bounds() const override { return g24_.Bounds(); }
  std::string Name() const override { return "counted g24"; }
  mutable std::atomic<long> calls{0};

 private:
  Cec2006 g24_{Cec2006Id::kG24};
};

TEST(Ga, ElitesKeepTheirStoredFitness) {
  // If elites were evaluated again their stored fitness would still match, so count the
  // problem's calls instead: the first population, then the children not answered by the
  // archive (FitnessArchive), and never an elite.
  const Counted p;
  GaOptions o;
  o.population = 20;  // elites ceil(0.05 * 20) = 1
  o.max_generations = 4;
  const GaState s = RunGa(p, o, 1);
  EXPECT_EQ(o.elite_count(), 1);
  EXPECT_EQ(s.evaluations, 20 + 4 * 19);
  EXPECT_EQ(p.calls.load(), 20 + 4 * 19 - s.reused);
  // The best never gets worse from one generation to the next.
  for (size_t g = 1; g < s.log.size(); ++g)
    EXPECT_FALSE(DebBetter(s.log[g - 1].best.f, s.log[g].best.f)) << "generation " << g;
}

TEST(Ga, ResumeFromCheckpointEqualsUninterrupted) {
  const Cec2006 p(Cec2006Id::kG06);
  GaOptions o;
  o.population = 30;
  o.max_generations = 12;
  o.seed = 5;
  const GaState full = RunGa(p, o, 1);
  ASSERT_EQ(full.generation, 12);

  GaOptions first = o;
  first.max_generations = 5;  // "killed" after generation 5
  const GaState part = RunGa(p, first, 2);
  EXPECT_EQ(part.stop_reason, "max_generations");
  // Through the text of a checkpoint, as --resume reads it.
  const GaState restored = StateFromJson(Json::parse(StateToJson(part).dump(2)));
  EXPECT_EQ(Dump(restored), Dump(part));
  const Ga ga(o);
  const GaState resumed = ga.Evolve(p, restored, BatchEvaluator(1));
  EXPECT_EQ(Dump(resumed), Dump(full));
}

TEST(Ga, EvolveRefusesAGeneVectorOfTheWrongLength) {
  // A state that ReadCheckpoint would refuse, given to Evolve directly: an exception, not a
  // read past the end of the short vector.
  const Cec2006 p(Cec2006Id::kG06);
  GaOptions o;
  o.population = 10;
  o.max_generations = 2;
  const Ga ga(o);
  GaState s = ga.Initialize(p, BatchEvaluator(1));
  s.population[3].x.pop_back();
  EXPECT_THROW(ga.Evolve(p, s, BatchEvaluator(1)), std::invalid_argument);
  s.population[3].x.assign(3, 50.0);
  EXPECT_THROW(ga.Evolve(p, s, BatchEvaluator(1)), std::invalid_argument);
}

TEST(Ga, ZeroGenerationsChangesNothing) {
  const Cec2006 p(Cec2006Id::kG24);
  GaOptions o;
  o.population = 10;
  o.max_generations = 0;
  const Ga ga(o);
  const GaState init = ga.Initialize(p, BatchEvaluator(1));
  const GaState after = ga.Evolve(p, init, BatchEvaluator(1));
  EXPECT_EQ(after.stop_reason, "max_generations");
  EXPECT_EQ(after.population, init.population);
  EXPECT_EQ(after.rng, init.rng);
  EXPECT_EQ(after.log, init.log);
  EXPECT_EQ(after.evaluations, 10);
  EXPECT_EQ(after.generation, 0);
}

TEST(Ga, StoppingRules) {
  const Cec2006 p(Cec2006Id::kG24);
  GaOptions o;
  o.population = 10;  // 1 elite, 9 children a generation
  o.max_generations = 1000;
  o.max_evaluations = 100;  // 10 + 10 * 9 = 100: ten generations fit, the eleventh would not
  o.max_stall_generations = 0;
  GaState s = RunGa(p, o, 1);
  EXPECT_EQ(s.stop_reason, "max_evaluations");
  EXPECT_EQ(s.evaluations, 100);
  EXPECT_EQ(s.generation, 10);

  o.max_evaluations = 0;
  o.max_stall_generations = 5;
  o.function_tolerance = 1e300;  // nothing counts as an improvement
  s = RunGa(p, o, 1);
  EXPECT_EQ(s.stop_reason, "max_stall_generations");
  EXPECT_EQ(s.generation, 5);
  EXPECT_EQ(s.log.back().stall, 5);
}

// g24 with holes: points with x0 > 2.5 throw, points with x1 > 3.6 return NaN.
class Holes final : public Problem {
 public:
  FitnessValue Fitness(const Genes& x) const override {
    if (x[0] > 2.5) throw std::runtime_error("simulated failure at x0 = " + std::to_string(x[0]));
    FitnessValue f = g24_.Fitness(x);
    if (x[1] > 3.6) f.J = NAN;
    return f;
  }
  tuner::Bounds Bounds() const override { return g24_.Bounds(); }
  std::string Name() const override { return "g24 with holes"; }

 private:
  Cec2006 g24_{Cec2006Id::kG24};
};

TEST(Ga, ThrowingOrNanIndividualsAreRankedNotFatal) {
  const Holes p;
  GaOptions o;
  o.population = 30;
  o.max_generations = 20;
  const Ga ga(o);
  const GaState init = ga.Initialize(p, BatchEvaluator(2));
  int failed = 0;
  for (const auto& ind : init.population) {
    if (!ind.f.error.empty()) {
      ++failed;
      EXPECT_NE(ind.f.error.find("simulated failure"), std::string::npos);
      EXPECT_TRUE(std::isinf(ind.f.J) && std::isinf(ind.f.violation));
    }
  }
  EXPECT_GT(failed, 0) << "the test needs failing individuals in the first population";
  const std::vector<int> order = RankOrder(init.population);
  EXPECT_FALSE(init.population[order.back()].f.error.empty()) << "failures rank last";
  const GaState s = ga.Evolve(p, init, BatchEvaluator(2));
  const Individual& best = Best(s);
  EXPECT_TRUE(best.f.error.empty());
  EXPECT_TRUE(best.f.feasible());
  EXPECT_LE(best.x[0], 2.5);
  EXPECT_LE(best.x[1], 3.6);
  // A failure survives the checkpoint text (inf is not a JSON number).
  const GaState back = StateFromJson(Json::parse(StateToJson(init).dump()));
  EXPECT_EQ(back.population, init.population);
}

TEST(FitnessArchive, EvaluatesEachDistinctPointOnceAndFailuresAgain) {
  const Counted p;
  const BatchEvaluator eval(2);
  FitnessArchive archive;
  const Genes a{1.0, 2.0}, b{1.5, 0.5}, c{0.25, 3.0}, bad{3.0, 1.0};
  const std::vector<FitnessValue> f = archive.Evaluate(p, eval, {a, b, a, c, b});
  EXPECT_EQ(p.calls.load(), 3);
  EXPECT_EQ(archive.reused(), 2);
  EXPECT_EQ(archive.size(), 3u);
  EXPECT_EQ(archive.evaluated(), 3);
  ASSERT_EQ(f.size(), 5u);
  for (const auto& [k, x] :
       std::vector<std::pair<int, Genes>>{{0, a}, {1, b}, {2, a}, {3, c}, {4, b}})
    EXPECT_EQ(f[k], p.Fitness(x)) << "point " << k;
  p.calls = 0;
  // Bits, not values: -0.0 is another point than 0.0.
  const std::vector<FitnessValue> g =
      archive.Evaluate(p, eval, {c, bad, Genes{0.0, 1.0}, Genes{-0.0, 1.0}, bad});
  EXPECT_EQ(p.calls.load(), 3);  // bad once in the batch, then 0.0 and -0.0
  EXPECT_EQ(archive.reused(), 4);
  EXPECT_EQ(archive.evaluated(), 6);
  EXPECT_EQ(archive.size(), 5u);  // the failure is not kept
  EXPECT_EQ(g[0], f[3]);
  EXPECT_NE(g[1].error.find("simulated failure"), std::string::npos);
  EXPECT_EQ(g[4], g[1]);
  // A failure is not kept: the next batch evaluates it again.
  EXPECT_EQ(archive.Find(bad), nullptr);
  p.calls = 0;
  archive.Evaluate(p, eval, {bad});
  EXPECT_EQ(p.calls.load(), 1);
}

TEST(Ga, RepeatedChildrenGetTheFitnessAnEvaluationGives) {
  // Scattered crossover on two genes gives a copy of a parent every other child: those are
  // answered by the archive, and every stored fitness is what Fitness gives for its genes.
  const Counted p;
  GaOptions o;
  o.population = 20;
  o.max_generations = 12;
  o.crossover = CrossoverKind::kScattered;
  const Ga ga(o);
  const BatchEvaluator eval(2);
  // Every child enters the next population: checking each population checks every value the
  // archive gave.
  int generations = 0;
  long checking = 0;  // the callback's own calls (between generations, none of the GA's)
  const GaState s = ga.Evolve(p, ga.Initialize(p, eval), eval, [&](const GaState& now) {
    ++generations;
    const long before = p.calls.load();
    for (const auto& ind : now.population)
      EXPECT_EQ(ind.f, SafeFitness(p, ind.x)) << "generation " << now.generation;
    checking += p.calls.load() - before;
  });
  EXPECT_EQ(generations, 12);
  EXPECT_GT(s.reused, 20) << s.reused;
  std::printf("reused %ld of %ld\n", s.reused, s.evaluations);
  EXPECT_EQ(p.calls.load() - checking, s.evaluations - s.reused);
  for (const auto& ind : s.population) EXPECT_EQ(ind.f, SafeFitness(p, ind.x));
  for (const auto& g : s.log)
    EXPECT_EQ(g.best.f, SafeFitness(p, g.best.x)) << "generation " << g.generation;
  // The same state with one thread, and after a resume (the archive starts again from the
  // checkpointed population, the values are the same).
  EXPECT_EQ(Dump(s), Dump(RunGa(p, o, 1)));
  GaOptions part = o;
  part.max_generations = 5;
  const GaState half = RunGa(p, part, 1);
  const GaState back = StateFromJson(Json::parse(StateToJson(half).dump()));
  EXPECT_EQ(Dump(Ga(o).Evolve(p, back, BatchEvaluator(2))), Dump(s));
  // A population of copies of one point that evaluated without an error, and children from
  // crossover alone: every child is that point, and the archive Evolve seeds from its starting
  // population answers them all (without the seeding the first child would be evaluated).
  GaState same = half;
  const auto fine = std::find_if(same.population.begin(), same.population.end(),
                                 [](const Individual& ind) { return ind.f.error.empty(); });
  ASSERT_NE(fine, same.population.end());
  const Individual copy = *fine;
  for (auto& ind : same.population) ind = copy;
  GaOptions copies = o;
  copies.crossover_fraction = 1.0;
  copies.max_generations = same.generation + 2;
  ASSERT_EQ(copies.crossover_count(), copies.children_per_generation());
  const long before = p.calls.load();
  const GaState more = Ga(copies).Evolve(p, same, eval);
  EXPECT_EQ(more.generation, same.generation + 2);
  EXPECT_EQ(p.calls.load(), before);
  EXPECT_EQ(more.reused - same.reused, 2 * copies.children_per_generation());
  for (const auto& ind : more.population) {
    EXPECT_EQ(ind.x, copy.x);
    EXPECT_EQ(ind.f, copy.f);
  }
}

TEST(GaOptions, BadOptionsThrowNamingTheField) {
  auto message = [](GaOptions o) {
    try {
      o.Validate();
    } catch (const ConfigError& e) {
      return std::string(e.what()) + " @" + e.path();
    }
    return std::string("no error");
  };
  GaOptions o;
  o.population = 2;
  EXPECT_EQ(message(o), "tuner.population = 2 violates tuner.population >= 4 @tuner.population");
  o = {};
  o.crossover_fraction = 1.5;
  EXPECT_EQ(message(o),
            "tuner.crossover_fraction = 1.5 violates 0 <= tuner.crossover_fraction <= 1 "
            "@tuner.crossover_fraction");
  o = {};
  o.max_evaluations = 10;
  EXPECT_EQ(message(o),
            "tuner.max_evaluations = 10 violates tuner.max_evaluations = 0 (no budget) or >= "
            "tuner.population (50) @tuner.max_evaluations");
  o = {};
  o.tournament_size = 0;
  EXPECT_NE(message(o).find("@tuner.tournament_size"), std::string::npos);
  o = {};
  o.mutation_probability = -0.1;
  EXPECT_NE(message(o).find("@tuner.mutation_probability"), std::string::npos);
  o = {};
  o.elite_fraction = 0.99;
  EXPECT_NE(message(o).find("@tuner.elite_fraction"), std::string::npos);
  EXPECT_THROW(Ga{o}, ConfigError);
  EXPECT_EQ(message(GaOptions{}), "no error");
}

TEST(GaOptions, MatlabStyleCounts) {
  GaOptions o;                         // population 50
  EXPECT_EQ(o.elite_count(), 3);       // ceil(0.05 * 50)
  EXPECT_EQ(o.crossover_count(), 38);  // round(0.8 * 47)
  EXPECT_EQ(o.children_per_generation() - o.crossover_count(), 9);
}

TEST(Nlopt, IsresOnG24IsDeterministicAndFeasible) {
  const Cec2006 p(Cec2006Id::kG24);
  const NloptOutcome a = RunIsres(p, {1.0, 1.0}, 40, 4000, 0.0, 3);
  const NloptOutcome b = RunIsres(p, {1.0, 1.0}, 40, 4000, 0.0, 3);
  EXPECT_EQ(a.best, b.best);
  EXPECT_EQ(a.evaluations, 4000);
  EXPECT_EQ(a.stop_reason, "max_evaluations");
  EXPECT_EQ(a.log.size(), 100u);
  EXPECT_TRUE(a.best.f.feasible());
  EXPECT_LE(std::abs(a.best.f.J - p.optimum()), 2e-2 * std::abs(p.optimum()));
}

TEST(Nlopt, CobylaPolishImprovesWithinItsBudget) {
  const Cec2006 p(Cec2006Id::kG24);
  Individual start{{2.3, 2.9}, p.Fitness({2.3, 2.9})};  // J = -5.2, both constraints inactive
  ASSERT_TRUE(start.f.feasible());
  GenerationLog from;
  from.generation = 7;
  from.evaluations = 300;
  const NloptOutcome r = PolishCobyla(p, start, 200, 0.05, 1e-8, 0.0, 50, from);
  EXPECT_EQ(r.evaluations, 200);
  EXPECT_EQ(r.stop_reason, "max_evaluations");
  EXPECT_TRUE(r.best.f.feasible());
  // COBYLA sees the violation max(0, g) as flat inside the feasible set, so it gets near the
  // optimum (-5.508) but not onto it; what it must do is improve and stay feasible.
  EXPECT_LT(r.best.f.J, -5.4);
  ASSERT_EQ(r.log.size(), 4u);
  EXPECT_EQ(r.log[0].generation, 8);
  EXPECT_EQ(r.log.back().evaluations, 500);
  const NloptOutcome again = PolishCobyla(p, start, 200, 0.05, 1e-8, 0.0, 50, from);
  EXPECT_EQ(again.best, r.best);
  // With no budget the start comes back unchanged.
  EXPECT_EQ(PolishCobyla(p, start, 0, 0.05, 1e-8, 0.0, 50, from).best, start);
}

}  // namespace
}  // namespace adaptune::tuner
