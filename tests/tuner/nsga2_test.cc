// NSGA-II on problems with known Pareto fronts (ZDT1, ZDT2, DTLZ2), its parts against hand
// computations and brute force (dominance sorting, crowding distance, hypervolume against a
// Monte Carlo estimate), determinism across thread counts and resume from a state read back.
#include "adaptune/tuner/nsga2.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "adaptune/tuner/rng.h"

namespace adaptune::tuner {
namespace {

// ZDT1 and ZDT2 (Zitzler, Deb, Thiele 2000), n = 30 genes in [0, 1]: the Pareto front is
// x2..xn = 0, f2 = 1 - sqrt(f1) (ZDT1) or 1 - f1^2 (ZDT2) for f1 in [0, 1].
class Zdt final : public MultiObjectiveProblem {
 public:
  Zdt(int which, int n = 30) : which_(which), n_(n) {}
  Value Evaluate(const Genes& x) const override {
    double s = 0.0;
    for (int i = 1; i < n_; ++i) s += x[i];
    const double g = 1.0 + 9.0 * s / (n_ - 1);
    const double f1 = x[0];
    const double h = which_ == 1 ? 1.0 - std::sqrt(f1 / g) : 1.0 - (f1 / g) * (f1 / g);
    return {{f1, g * h}, {g}};
  }
  tuner::Bounds Bounds() const override { return {Genes(n_, 0.0), Genes(n_, 1.0)}; }
  std::string Name() const override { return "ZDT" + std::to_string(which_); }
  std::vector<std::string> ObjectiveNames() const override { return {"f1", "f2"}; }
  std::vector<std::string> ExtraNames() const override { return {"g"}; }
  static double Front(int which, double f1) {
    return which == 1 ? 1.0 - std::sqrt(f1) : 1.0 - f1 * f1;
  }

 private:
  int which_, n_;
};

// DTLZ2 (Deb, Thiele, Laumanns, Zitzler 2002), 3 objectives, 12 genes: the front is the part
// of the unit sphere in the positive octant (x3..x12 = 0.5).
class Dtlz2 final : public MultiObjectiveProblem {
 public:
  Value Evaluate(const Genes& x) const override {
    double g = 0.0;
    for (size_t i = 2; i < x.size(); ++i) g += (x[i] - 0.5) * (x[i] - 0.5);
    const double a = x[0] * std::numbers::pi / 2, b = x[1] * std::numbers::pi / 2;
    return {{(1 + g) * std::cos(a) * std::cos(b), (1 + g) * std::cos(a) * std::sin(b),
             (1 + g) * std::sin(a)},
            {}};
  }
  tuner::Bounds Bounds() const override { return {Genes(12, 0.0), Genes(12, 1.0)}; }
  std::string Name() const override { return "DTLZ2"; }
  std::vector<std::string> ObjectiveNames() const override { return {"f1", "f2", "f3"}; }
};

Nsga2State RunNsga(const MultiObjectiveProblem& p, const Nsga2Options& o, int threads) {
  const Nsga2 nsga(o);
  const BatchEvaluator eval(threads);
  return nsga.Evolve(p, nsga.Initialize(p, eval), eval);
}

std::vector<std::vector<double>> FrontObjectives(const Nsga2State& s) {
  std::vector<std::vector<double>> f;
  for (int i : FirstFront(s.population)) f.push_back(s.population[i].f);
  return f;
}

Nsga2Options ZdtOptions(std::uint64_t seed) {
  Nsga2Options o;
  o.population = 100;
  o.max_generations = 250;
  o.seed = seed;
  o.crossover_probability = 0.9;
  o.sbx_eta = 15;
  o.mutation_eta = 20;
  o.mutation_probability = 1.0 / 30;
  return o;
}

TEST(Dominance, Basics) {
  EXPECT_TRUE(Dominates({1, 2}, {1, 3}));
  EXPECT_TRUE(Dominates({0, 2}, {1, 3}));
  EXPECT_FALSE(Dominates({1, 2}, {1, 2}));   // equal: neither
  EXPECT_FALSE(Dominates({0, 3}, {1, 2}));   // a trade-off
  EXPECT_TRUE(Dominates({5, 5}, {NAN, 5}));  // NaN counts as +inf
  EXPECT_FALSE(Dominates({NAN, 5}, {5, 5}));
}

TEST(Dominance, FrontsAgreeWithBruteForce) {
  // Each point of front k is dominated by a point of front k-1 and by none of fronts >= k, on
  // random integer points in 3 objectives (many ties and duplicates).
  Rng rng(3);
  std::vector<std::vector<double>> f(120);
  for (auto& p : f)
    for (int k = 0; k < 3; ++k) p.push_back(static_cast<double>(rng.Below(8)));
  const auto fronts = NonDominatedFronts(f);
  std::vector<int> front_of(f.size(), -1);
  size_t total = 0;
  for (size_t k = 0; k < fronts.size(); ++k) {
    total += fronts[k].size();
    EXPECT_TRUE(std::is_sorted(fronts[k].begin(), fronts[k].end()));
    for (int i : fronts[k]) front_of[i] = static_cast<int>(k);
  }
  ASSERT_EQ(total, f.size());
  for (size_t i = 0; i < f.size(); ++i) {
    bool by_previous = false;
    for (size_t j = 0; j < f.size(); ++j) {
      if (!Dominates(f[j], f[i])) continue;
      EXPECT_LT(front_of[j], front_of[i]) << i << " dominated by " << j;
      by_previous = by_previous || front_of[j] == front_of[i] - 1;
    }
    EXPECT_EQ(by_previous, front_of[i] > 0) << i;
  }
}

TEST(Crowding, HandComputed) {
  // Sorted by f1: 0, 1, 2, 4 (range 4); by f2: 0, 1, 2, 4 (range 4). (1,2): 2/4 + 3/4;
  // (2,1): 3/4 + 2/4; the ends infinite.
  const std::vector<std::vector<double>> f = {{2, 1}, {0, 4}, {4, 0}, {1, 2}};
  const auto d = CrowdingDistance(f, {0, 1, 2, 3});
  EXPECT_DOUBLE_EQ(d[0], 1.25);
  EXPECT_TRUE(std::isinf(d[1]));
  EXPECT_TRUE(std::isinf(d[2]));
  EXPECT_DOUBLE_EQ(d[3], 1.25);
  // A constant objective adds nothing.
  const auto e = CrowdingDistance({{0, 1}, {1, 1}, {3, 1}}, {0, 1, 2});
  EXPECT_DOUBLE_EQ(e[1], 1.0);
}

TEST(Hypervolume, HandComputed) {
  EXPECT_DOUBLE_EQ(Hypervolume({{1, 3}, {2, 2}, {3, 1}}, {4, 4}), 6.0);
  // A dominated point and one outside the reference add nothing.
  EXPECT_DOUBLE_EQ(Hypervolume({{1, 3}, {2, 2}, {3, 1}, {3, 3}, {0, 5}}, {4, 4}), 6.0);
  EXPECT_DOUBLE_EQ(Hypervolume({{0, 0, 0}}, {1, 2, 3}), 6.0);
  // Two boxes of volume 4 and 2 overlapping in a unit cube.
  EXPECT_DOUBLE_EQ(Hypervolume({{0, 0, 1}, {1, 1, 0}}, {2, 2, 2}), 5.0);
  EXPECT_EQ(Hypervolume({}, {1, 1}), 0.0);
  EXPECT_EQ(Hypervolume({{1, 0}}, {1, 1}), 0.0);  // on the reference: not strictly inside
}

TEST(Hypervolume, AgreesWithMonteCarloIn3d) {
  // 25 random points in [0, 1]^3 against (1, 1, 1): the exact value against the fraction of
  // 400000 uniform samples dominated by some point (standard error < 0.0008).
  Rng rng(11);
  std::vector<std::vector<double>> pts(25);
  for (auto& p : pts)
    for (int k = 0; k < 3; ++k) p.push_back(0.3 + 0.7 * rng.Uniform01());
  const double hv = Hypervolume(pts, {1, 1, 1});
  long hit = 0;
  const long n = 400000;
  for (long s = 0; s < n; ++s) {
    const std::vector<double> y = {rng.Uniform01(), rng.Uniform01(), rng.Uniform01()};
    for (const auto& p : pts)
      if (p[0] <= y[0] && p[1] <= y[1] && p[2] <= y[2]) {
        ++hit;
        break;
      }
  }
  EXPECT_GT(hv, 0.05);
  EXPECT_NEAR(hv, static_cast<double>(hit) / n, 0.004);
}

// The analytic hypervolume of ZDT1/ZDT2's front against (1.1, 1.1):
// integral over f1 in [0, 1] of (1.1 - front(f1)) plus the strip f1 in [1, 1.1] of height 1.1.
// ZDT1: 0.1 + 2/3 + 0.11; ZDT2: 0.1 + 1/3 + 0.11.
double ZdtTrueHypervolume(int which) { return which == 1 ? 0.21 + 2.0 / 3 : 0.21 + 1.0 / 3; }

class ZdtFront : public ::testing::TestWithParam<int> {};

TEST_P(ZdtFront, ReachesTheAnalyticFront) {
  // Tolerances: after 250 generations of 100 (Deb 2002's setting) the front's IGD to 1001
  // points of the analytic front is below 0.01 (measured 0.0048-0.0053 over these seeds), its
  // hypervolume within 2 % of the analytic front's (measured 0.8-0.9 % short on ZDT1, 1.3-1.5 %
  // on ZDT2: a set of 100 points cannot cover the whole area under a curve), and every point's
  // g within 5 % of 1, the front's value (measured at most 1.022).
  const int which = GetParam();
  const Zdt p(which);
  std::vector<std::vector<double>> truth;
  for (int i = 0; i <= 1000; ++i) truth.push_back({i / 1000.0, Zdt::Front(which, i / 1000.0)});
  for (std::uint64_t seed : {1, 2, 3}) {
    const Nsga2State s = RunNsga(p, ZdtOptions(seed), 2);
    const auto front = FrontObjectives(s);
    const double igd = Igd(front, truth);
    const double hv = Hypervolume(front, {1.1, 1.1});
    EXPECT_LT(igd, 0.01) << "ZDT" << which << " seed " << seed;
    EXPECT_GT(hv, 0.98 * ZdtTrueHypervolume(which)) << "ZDT" << which << " seed " << seed;
    EXPECT_LE(hv, ZdtTrueHypervolume(which)) << "cannot beat the true front";
    EXPECT_GE(front.size(), 90u);
    // Every point of the front near the analytic curve (g close to 1).
    for (int i : FirstFront(s.population)) EXPECT_LT(s.population[i].extras[0], 1.05);
    EXPECT_EQ(s.evaluations, 100L * 251);
    EXPECT_EQ(s.log.size(), 251u);
    std::printf("ZDT%d seed %d: IGD %.5f, HV %.5f of %.5f, %zu points\n", which,
                static_cast<int>(seed), igd, hv, ZdtTrueHypervolume(which), front.size());
  }
}

INSTANTIATE_TEST_SUITE_P(Zdt1And2, ZdtFront, ::testing::Values(1, 2));

TEST(Nsga2, Dtlz2ThreeObjectivesOnTheSphere) {
  // The front is ||f|| = 1. NSGA-II's crowding distance is known to be weak in 3 objectives (a
  // few points stay slightly off the surface), so the test bounds the mean distance to the
  // sphere (below 0.015; measured 0.0075) and the worst (below 0.1; measured 0.030), and the
  // hypervolume against (1.1, 1.1, 1.1), which for the whole sphere octant is
  // 1.1^3 - pi/6 = 0.8074: above 0.66 (measured 0.691 with 100 points).
  Nsga2Options o;
  o.population = 100;
  o.max_generations = 250;
  o.mutation_probability = 1.0 / 12;
  const Nsga2State s = RunNsga(Dtlz2(), o, 2);
  const auto front = FrontObjectives(s);
  double worst = 0.0, mean = 0.0;
  for (const auto& f : front) {
    const double d = std::abs(std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) - 1.0);
    worst = std::max(worst, d);
    mean += d / front.size();
  }
  EXPECT_LT(mean, 0.015);
  EXPECT_LT(worst, 0.1);
  const double hv = Hypervolume(front, {1.1, 1.1, 1.1});
  EXPECT_GT(hv, 0.66);
  EXPECT_LT(hv, 1.331 - std::numbers::pi / 6);
  std::printf("DTLZ2: mean | ||f|| - 1 | %.4f, worst %.4f, HV %.4f, %zu points\n", mean, worst, hv,
              front.size());
}

TEST(Nsga2, SameSeedSameStateWhateverTheThreads) {
  const Zdt p(1);
  Nsga2Options o = ZdtOptions(7);
  o.population = 24;
  o.max_generations = 15;
  const Nsga2State one = RunNsga(p, o, 1), two = RunNsga(p, o, 2), four = RunNsga(p, o, 4);
  EXPECT_EQ(ToJson(one).dump(), ToJson(two).dump());
  EXPECT_EQ(ToJson(one).dump(), ToJson(four).dump());
  o.seed = 8;
  EXPECT_NE(ToJson(one).dump(), ToJson(RunNsga(p, o, 2)).dump());
}

TEST(Nsga2, ResumeFromAStateReadBackEqualsAnUninterruptedRun) {
  const Zdt p(2);
  Nsga2Options o = ZdtOptions(5);
  o.population = 30;
  o.max_generations = 12;
  const Nsga2State full = RunNsga(p, o, 2);
  Nsga2Options part = o;
  part.max_generations = 5;
  const Nsga2State half = RunNsga(p, part, 1);
  ASSERT_EQ(half.generation, 5);
  // Through text, as a checkpoint: every double must read back bit for bit.
  const Json j = Json::parse(ToJson(half).dump());
  const Nsga2State back = Nsga2StateFromJson(j, "state");
  EXPECT_EQ(back, half);
  CheckState(back, p, o, "state");
  const Nsga2 nsga(o);
  const Nsga2State resumed = nsga.Evolve(p, back, BatchEvaluator(2));
  EXPECT_EQ(resumed, full);
  EXPECT_EQ(ToJson(resumed).dump(), ToJson(full).dump());
}

TEST(Nsga2, RepeatedChildrenGetTheValuesAnEvaluationGives) {
  // ZDT1 with two genes that counts its evaluations: a child that no crossover and no mutation
  // touched repeats its parent, and the archive answers it.
  class Counted final : public MultiObjectiveProblem {
   public:
    Value Evaluate(const Genes& x) const override {
      calls.fetch_add(1);
      return zdt_.Evaluate(x);
    }
    tuner::Bounds Bounds() const override { return zdt_.Bounds(); }
    std::string Name() const override { return "counted ZDT1"; }
    std::vector<std::string> ObjectiveNames() const override { return zdt_.ObjectiveNames(); }
    std::vector<std::string> ExtraNames() const override { return zdt_.ExtraNames(); }
    mutable std::atomic<long> calls{0};

   private:
    Zdt zdt_{1, 2};
  };
  const Counted p;
  Nsga2Options o = ZdtOptions(3);
  o.population = 20;
  o.max_generations = 10;
  o.mutation_probability = 0.25;
  const Nsga2State s = RunNsga(p, o, 2);
  EXPECT_GT(s.reused, 10) << s.reused;
  std::printf("reused %ld of %ld\n", s.reused, s.evaluations);
  EXPECT_EQ(p.calls.load(), s.evaluations - s.reused);
  for (const auto& ind : s.population) {
    const MultiObjectiveProblem::Value v = p.Evaluate(ind.x);
    EXPECT_EQ(ind.f, v.objectives);
    EXPECT_EQ(ind.extras, v.extras);
  }
  EXPECT_EQ(ToJson(s).dump(), ToJson(RunNsga(p, o, 1)).dump());
  // Without crossover and mutation every child copies a member of the starting population:
  // the archive Evolve seeds from that population answers them all, and nothing is evaluated.
  Nsga2Options copies = o;
  copies.crossover_probability = 0.0;
  copies.mutation_probability = 0.0;
  copies.max_generations = s.generation + 2;
  const long before = p.calls.load();
  const Nsga2State more = Nsga2(copies).Evolve(p, s, BatchEvaluator(2));
  EXPECT_EQ(p.calls.load(), before);
  EXPECT_EQ(more.reused - s.reused, 2 * copies.population);
}

TEST(Nsga2, CheckStateNamesTheField) {
  const Zdt p(1, 4);
  Nsga2Options o = ZdtOptions(1);
  o.population = 8;
  o.max_generations = 3;
  const Nsga2State s = RunNsga(p, o, 1);
  auto field = [&](Nsga2State t, const Nsga2Options& opt) {
    try {
      CheckState(t, p, opt, "cp.state");
    } catch (const ConfigError& e) {
      return e.path();
    }
    return std::string("(none)");
  };
  EXPECT_EQ(field(s, o), "(none)");
  Nsga2State t = s;
  t.population[2].x[1] = 1.5;
  EXPECT_EQ(field(t, o), "cp.state.population[2].x[1]");
  t = s;
  t.population.pop_back();
  EXPECT_EQ(field(t, o), "cp.state.population");
  t = s;
  t.evaluations += 1;
  EXPECT_EQ(field(t, o), "cp.state.evaluations");
  t = s;
  t.rng = "garbage";
  EXPECT_EQ(field(t, o), "cp.state.rng");
  Nsga2Options fewer = o;
  fewer.max_generations = 2;
  EXPECT_EQ(field(s, fewer), "cp.state.generation");
  Nsga2Options other = o;
  other.seed = 2;
  EXPECT_EQ(field(s, other), "cp.state.seed");
  // Malformed JSON types.
  Json j = ToJson(s);
  j["population"][0]["x"][0] = "inf";
  EXPECT_THROW(Nsga2StateFromJson(j, "cp.state"), ConfigError);
  j = ToJson(s);
  j["extra"] = 1;
  try {
    Nsga2StateFromJson(j, "cp.state");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "cp.state.extra");
  }
}

// Throws for x0 > 0.8: such points get +inf objectives, the run goes on.
class Throwing final : public MultiObjectiveProblem {
 public:
  Value Evaluate(const Genes& x) const override {
    if (x[0] > 0.8) throw std::runtime_error("region not evaluable");
    return {{x[0], 1.0 - x[0] + x[1]}, {}};
  }
  tuner::Bounds Bounds() const override { return {{0, 0}, {1, 1}}; }
  std::string Name() const override { return "throwing"; }
  std::vector<std::string> ObjectiveNames() const override { return {"a", "b"}; }
};

TEST(Nsga2, FailedEvaluationsAreDominatedNotFatal) {
  Nsga2Options o;
  o.population = 20;
  o.max_generations = 10;
  const Nsga2State s = RunNsga(Throwing(), o, 2);
  for (int i : FirstFront(s.population)) {
    EXPECT_TRUE(s.population[i].error.empty());
    EXPECT_LE(s.population[i].x[0], 0.8);
  }
  const auto init = Nsga2(o).Initialize(Throwing(), BatchEvaluator(1));
  int failed = 0;
  for (const auto& ind : init.population)
    if (!ind.error.empty()) {
      ++failed;
      EXPECT_TRUE(std::isinf(ind.f[0]) && std::isinf(ind.f[1]));
      EXPECT_EQ(ind.error, "region not evaluable");
    }
  EXPECT_GT(failed, 0);  // 20 uniform draws, P(none above 0.8) = 0.8^20 ~ 1 %: seed 1 has some
}

TEST(Nsga2, BadOptionsNameTheField) {
  auto field = [](Nsga2Options o) {
    try {
      o.Validate("pareto");
    } catch (const ConfigError& e) {
      return e.path();
    }
    return std::string("(none)");
  };
  Nsga2Options o;
  EXPECT_EQ(field(o), "(none)");
  o.population = 3;
  EXPECT_EQ(field(o), "pareto.population");
  o = {};
  o.crossover_probability = 1.5;
  EXPECT_EQ(field(o), "pareto.crossover_probability");
  o = {};
  o.mutation_probability = -0.1;
  EXPECT_EQ(field(o), "pareto.mutation_probability");
  o = {};
  o.sbx_eta = INFINITY;
  EXPECT_EQ(field(o), "pareto.sbx_eta");
}

TEST(Nsga2, SeedPointsAreMembersOfTheInitialPopulation) {
  const Zdt p(1, 3);
  Nsga2Options o;
  o.population = 6;
  const Nsga2 nsga(o);
  const auto s = nsga.Initialize(p, BatchEvaluator(1), {{0.5, 0.0, 0.0}});
  EXPECT_EQ(s.population[0].x, (Genes{0.5, 0.0, 0.0}));
  EXPECT_DOUBLE_EQ(s.population[0].f[1], 1.0 - std::sqrt(0.5));
  EXPECT_THROW(nsga.Initialize(p, BatchEvaluator(1), {{1.5, 0.0, 0.0}}), std::invalid_argument);
}

}  // namespace
}  // namespace adaptune::tuner
