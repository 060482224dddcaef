#include "adaptune/evaluators/monte_carlo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "adaptune/evaluators/statistics.h"
#include "adaptune/src/lanes.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

// The message of the ConfigError `f` throws ("" if it does not throw).
template <class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// P(X >= k) for X ~ Binomial(n, p), summed directly.
double UpperTail(int k, int n, double p) {
  double s = 0.0;
  for (int i = k; i <= n; ++i)
    s += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) +
                  i * std::log(p) + (n - i) * std::log1p(-p));
  return s;
}

TEST(MontecarloStatistics, ClopperPearsonMatchesTabulatedIntervals) {
  // R's binom.test(k, n)$conf.int (the exact interval), printed to 7 significant digits.
  struct Case {
    int k, n;
    double lo, hi;
  };
  for (const Case& c : {Case{5, 10, 0.1870860, 0.8129140}, Case{3, 10, 0.06673951, 0.6524529},
                        Case{50, 100, 0.3983211, 0.6016789}}) {
    const auto [lo, hi] = ClopperPearson(c.k, c.n);
    EXPECT_NEAR(lo, c.lo, 5e-7 * std::max(1.0, c.lo * 10)) << c.k << "/" << c.n;
    EXPECT_NEAR(hi, c.hi, 5e-7) << c.k << "/" << c.n;
  }
  // Closed forms: k = 0 gives [0, 1 - (alpha/2)^(1/n)], k = n the mirror image, and k = 1 the
  // lower end 1 - (1 - alpha/2)^(1/n) (I_x(1, b) = 1 - (1 - x)^b).
  for (int n : {1, 10, 1000}) {
    const auto [lo0, hi0] = ClopperPearson(0, n);
    EXPECT_EQ(lo0, 0.0);
    EXPECT_NEAR(hi0, 1.0 - std::pow(0.025, 1.0 / n), 1e-13);
    const auto [lon, hin] = ClopperPearson(n, n);
    EXPECT_NEAR(lon, std::pow(0.025, 1.0 / n), 1e-13);
    EXPECT_EQ(hin, 1.0);
    EXPECT_NEAR(ClopperPearson(1, n).first, 1.0 - std::pow(0.975, 1.0 / n), 1e-13);
  }
  EXPECT_NEAR(ClopperPearson(0, 10).second, 0.3084971, 1e-7);  // the classic 0 of 10
  // The definition: P(X >= k | lower) = alpha/2 and P(X <= k | upper) = alpha/2.
  for (int n : {7, 40, 300})
    for (int k = 1; k < n; k += std::max(1, n / 6)) {
      const auto [lo, hi] = ClopperPearson(k, n);
      EXPECT_NEAR(UpperTail(k, n, lo), 0.025, 1e-10) << k << "/" << n;
      EXPECT_NEAR(1.0 - UpperTail(k + 1, n, hi), 0.025, 1e-10) << k << "/" << n;
      // Symmetry: the interval of n - k is the mirror image.
      const auto [lo2, hi2] = ClopperPearson(n - k, n);
      EXPECT_NEAR(lo2, 1.0 - hi, 1e-12);
      EXPECT_NEAR(hi2, 1.0 - lo, 1e-12);
    }
  EXPECT_THROW(ClopperPearson(3, 2), std::invalid_argument);
  EXPECT_THROW(ClopperPearson(0, 0), std::invalid_argument);
}

TEST(MontecarloStatistics, NormalQuantileInvertsTheCdfToRoundOff) {
  // Tabulated quantiles (to 16 digits).
  EXPECT_NEAR(NormalQuantile(0.975), 1.959963984540054, 1e-15);
  EXPECT_NEAR(NormalQuantile(0.999), 3.090232306167814, 1e-14);
  EXPECT_NEAR(NormalQuantile(1e-10), -6.361340902404056, 1e-13);
  EXPECT_EQ(NormalQuantile(0.5), 0.0);
  for (double p : {1e-300, 1e-20, 1e-10, 1e-3, 0.02425, 0.2, 0.3, 0.5, 0.7, 0.9, 0.975}) {
    const double z = NormalQuantile(p);
    EXPECT_NEAR(NormalCdf(z) / p, 1.0, 1e-13) << p;
    // Symmetry where 1 - p is exact enough (1 - 1e-10 carries only 6 digits of p).
    if (p >= 1e-3) {
      EXPECT_NEAR(NormalQuantile(1.0 - p), -z, 1e-12 * std::max(1.0, std::abs(z))) << p;
    }
  }
  EXPECT_THROW(NormalQuantile(1.5), std::invalid_argument);
}

TEST(MontecarloStatistics, SpearmanUsesMeanRanksForTies) {
  EXPECT_EQ(Ranks({3.0, 1.0, 2.0, 2.0, INFINITY}), (std::vector<double>{4, 1, 2.5, 2.5, 5}));
  const std::vector<double> x = {1, 2, 3, 4, 5, 6};
  EXPECT_DOUBLE_EQ(SpearmanCorrelation(x, {1, 4, 9, 16, 25, 36}), 1.0);  // monotone
  EXPECT_DOUBLE_EQ(SpearmanCorrelation(x, {6, 5, 4, 3, 2, 1}), -1.0);
  EXPECT_EQ(SpearmanCorrelation(x, {2, 2, 2, 2, 2, 2}), 0.0);  // constant
  // 1 - 6 sum d^2 / (n (n^2 - 1)) without ties: d = (0, 0, 1, -1, 0, 0) gives 1 - 12/210.
  EXPECT_NEAR(SpearmanCorrelation(x, {1, 2, 4, 3, 5, 6}), 1.0 - 12.0 / 210.0, 1e-15);
  // With ties: the Pearson correlation of the mean ranks (1, 2.5, 2.5, 4) and (1, 4, 2.5, 2.5)
  // is 2.25 / 4.5 = 0.5; the shortcut 1 - 6 sum d^2 / (n (n^2 - 1)) would give 0.55.
  EXPECT_NEAR(SpearmanCorrelation({1, 2, 2, 3}, {1, 3, 2, 2}), 0.5, 1e-15);
  EXPECT_THROW(Ranks({1.0, NAN}), std::invalid_argument);
}

// N draws of one parameter through DrawSample (the sampler the CLI uses).
std::vector<double> Draws(const UncertainParameter& p, int n, std::uint64_t seed = 7) {
  MonteCarloParams mc;
  mc.parameters = {p};
  std::vector<double> v(n);
  for (int k = 0; k < n; ++k) v[k] = DrawSample(mc, seed, k)[0];
  return v;
}

void ExpectMoments(const std::vector<double>& v, double mean, double var, const std::string& what) {
  const double n = static_cast<double>(v.size());
  const double m = std::accumulate(v.begin(), v.end(), 0.0) / n;
  double s2 = 0.0;
  for (double x : v) s2 += (x - m) * (x - m);
  s2 /= n - 1.0;
  // Five standard errors: the mean's sqrt(var / n), the variance's about var sqrt(2 / n) (a
  // little more for heavy tails; the distributions here have none).
  EXPECT_NEAR(m, mean, 5.0 * std::sqrt(var / n)) << what;
  EXPECT_NEAR(s2, var, 5.0 * var * std::sqrt(2.0 / n)) << what;
}

TEST(MontecarloSampler, DistributionsHaveTheirMoments) {
  const int n = 200000;
  UncertainParameter p;
  p.path = "plant.Ma";
  p.distribution = Distribution::kNormal;
  p.mean = -0.484;
  p.sigma = 0.25;
  ExpectMoments(Draws(p, n), p.mean, p.sigma * p.sigma, "normal");
  {
    // The Kolmogorov-Smirnov distance to Phi: below the 0.1 % critical value 1.95 / sqrt(n).
    std::vector<double> v = Draws(p, n, 11);
    std::sort(v.begin(), v.end());
    double d = 0.0;
    for (int i = 0; i < n; ++i) {
      const double F = NormalCdf((v[i] - p.mean) / p.sigma);
      d = std::max({d, std::abs(F - double(i) / n), std::abs(F - double(i + 1) / n)});
    }
    EXPECT_LT(d, 1.95 / std::sqrt(double(n)));
  }
  // Truncated to [-1, 0]: alpha = -2.064, beta = 1.936 (asymmetric on purpose, and a case
  // mirrored by the sampler: [mean - 0.25, mean + 0.75]).
  for (auto [a, b] : {std::pair{-1.0, 0.0}, std::pair{-0.734, 0.266}, std::pair{-0.6, -0.484}}) {
    p.truncated = true;
    p.min = a;
    p.max = b;
    const double al = (a - p.mean) / p.sigma, be = (b - p.mean) / p.sigma;
    auto phi = [](double z) { return std::exp(-0.5 * z * z) / std::sqrt(2.0 * M_PI); };
    const double Z = NormalCdf(be) - NormalCdf(al);
    const double r = (phi(al) - phi(be)) / Z;
    const double mean = p.mean + p.sigma * r;
    const double var = p.sigma * p.sigma * (1.0 + (al * phi(al) - be * phi(be)) / Z - r * r);
    const std::vector<double> v = Draws(p, n);
    ExpectMoments(v, mean, var,
                  "truncated normal [" + std::to_string(a) + ", " + std::to_string(b) + "]");
    for (double x : v) ASSERT_TRUE(x >= a && x <= b) << x;
  }
  p = UncertainParameter{};
  p.path = "plant.Me";
  p.distribution = Distribution::kUniform;
  p.min = -92.856;
  p.max = -61.904;
  ExpectMoments(Draws(p, n), 0.5 * (p.min + p.max), std::pow(p.max - p.min, 2) / 12.0, "uniform");
  p.distribution = Distribution::kLogUniform;
  p.min = 0.5;
  p.max = 2.0;
  {
    const double L = std::log(p.max / p.min);
    const double mean = (p.max - p.min) / L;
    const double m2 = (p.max * p.max - p.min * p.min) / (2.0 * L);
    ExpectMoments(Draws(p, n), mean, m2 - mean * mean, "loguniform");
  }
  p.distribution = Distribution::kBernoulli;
  p.p = 0.3;
  ExpectMoments(Draws(p, n), 0.3, 0.21, "bernoulli");
}

TEST(MontecarloSampler, SampleDependsOnlyOnSeedIndexAndParameter) {
  EXPECT_EQ(SampleUniform(1, 5, 2), SampleUniform(1, 5, 2));
  EXPECT_NE(SampleUniform(1, 5, 2), SampleUniform(1, 5, 3));
  EXPECT_NE(SampleUniform(1, 5, 2), SampleUniform(1, 6, 2));
  EXPECT_NE(SampleUniform(1, 5, 2), SampleUniform(2, 5, 2));
  // SplitMix64's first outputs from state 0 (Vigna's reference splitmix64.c): the mixing is
  // the published one, so a sample is reproducible from the documentation alone.
  EXPECT_EQ(SplitMix64(0), 0xe220a8397b1dcdafULL);
  for (std::uint64_t k = 0; k < 1000; ++k) {
    const double u = SampleUniform(3, k, 0);
    ASSERT_GT(u, 0.0);
    ASSERT_LT(u, 1.0);
  }
  // The ends, which 1000 draws would never reach: exact, and never 0 or 1.
  EXPECT_EQ(UnitFromBits(0), 0x1.0p-53);
  EXPECT_EQ(UnitFromBits(~std::uint64_t{0}), 1.0 - 0x1.0p-53);
  EXPECT_EQ(UnitFromBits(std::uint64_t{1} << 63), 0.5 + 0x1.0p-53);
}

const char* kTwoParameters =
    R"(montecarlo.parameters=[{"path": "plant.Ma", "distribution": "normal", "mean": -0.484,)"
    R"( "sigma": 0.25, "truncation": [-1.0, 0.5]}, {"path": "input.tau", "distribution": )"
    R"("uniform", "min": 0.0, "max": 0.05}])";

TEST(MontecarloEvaluation, ResultsDoNotDependOnThreadsOrOnWhichIndicesRun) {
  const CaseConfig cfg = PaperCase({kTwoParameters, "map.after_step=10"});
  const MapParams map = ReadMapParams(cfg);
  MonteCarloParams mc = ReadMonteCarloParams(cfg);
  const std::vector<ControllerKind> ks = {ControllerKind::kBaseline, ControllerKind::kMrac};
  std::vector<std::uint64_t> all(8);
  std::iota(all.begin(), all.end(), std::uint64_t{0});
  MonteCarloOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const auto a = EvaluateSamples(cfg, map, mc, ks, 5, all, one);
  const auto b = EvaluateSamples(cfg, map, mc, ks, 5, all, two);
  const auto c = EvaluateSamples(cfg, map, mc, ks, 5, {6, 2}, two);
  ASSERT_EQ(a.size(), 8u);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(a[i].ok()) << a[i].point.error;
    EXPECT_EQ(a[i].point.values, b[i].point.values);
    for (size_t k = 0; k < ks.size(); ++k) {
      EXPECT_EQ(a[i].outcomes[k].step.metrics.overshoot, b[i].outcomes[k].step.metrics.overshoot);
      EXPECT_EQ(a[i].outcomes[k].step.level, b[i].outcomes[k].step.level);
    }
  }
  EXPECT_EQ(c[0].index, 6u);
  EXPECT_EQ(c[0].point.values, a[6].point.values);
  EXPECT_EQ(c[1].point.values, a[2].point.values);
  EXPECT_EQ(c[0].outcomes[1].step.metrics.settle1_s, a[6].outcomes[1].step.metrics.settle1_s);
  // The sample's case is the map's step on the drawn plant: the same as a map cell there.
  const std::vector<double> v = a[3].point.values;
  CaseConfig direct =
      PaperCase({kTwoParameters, "map.after_step=10", "plant.pitch_break=false",
                 "plant.Ma=" + FormatNumber(v[0]), "input.tau=" + FormatNumber(v[1])});
  const CellOutcome ref =
      EvaluateStep(direct, map, ClosedLoop(direct, ControllerKind::kMrac), map.step_amplitude);
  EXPECT_EQ(ref.metrics.overshoot, a[3].outcomes[1].step.metrics.overshoot);
  EXPECT_EQ(ref.metrics.settle1_s, a[3].outcomes[1].step.metrics.settle1_s);
  EXPECT_EQ(a[3].point.overrides.front(), "plant.pitch_break=false");
  // Level statistics are counts of the rows.
  const LevelStatistics s = CountLevels(a, 0);
  EXPECT_EQ(s.samples, 8u);
  EXPECT_EQ(s.counts[0] + s.counts[1] + s.counts[2] + s.counts[3], 8u);
}

// Samples evaluated in chunks (each controller's step runs of a chunk side by side in the
// batched kernel's lanes) get exactly what each gets alone: outcomes, tuning-command costs, and
// an inadmissible point's error among admissible ones.
TEST(MontecarloEvaluation, ChunksInLanesAreThePointsOneByOne) {
  const std::uint64_t fallbacks = BatchFallbacks();
  const CaseConfig cfg =
      PaperCase({kTwoParameters, "map.after_step=10", "montecarlo.tuning_command=true"});
  const MapParams map = ReadMapParams(cfg);
  const MonteCarloParams mc = ReadMonteCarloParams(cfg);
  const std::vector<ControllerKind> ks = {ControllerKind::kBaseline, ControllerKind::kMrac,
                                          ControllerKind::kL1};
  std::vector<std::vector<double>> values;
  std::vector<std::uint64_t> indices;
  // One more admissible sample than one kernel's lanes (8 with AVX-512), so that EvaluatePoints
  // below cuts them into several chunks.
  const auto samples = static_cast<std::uint64_t>(BestBatchWidth()) + 1;
  for (std::uint64_t i = 0; i < samples; ++i) {
    values.push_back(DrawSample(mc, 3, i));
    indices.push_back(i);
  }
  values.insert(values.begin() + 2, std::vector<double>{-0.484, -0.01});  // tau < 0: refused
  indices.insert(indices.begin() + 2, 99);
  const std::vector<DispersedResult> all = EvaluatePointBatch(cfg, map, mc, ks, values, indices);
  ASSERT_EQ(all.size(), values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    SCOPED_TRACE(i);
    const DispersedResult one = EvaluatePoint(cfg, map, mc, ks, values[i], indices[i]);
    EXPECT_EQ(all[i].index, one.index);
    EXPECT_EQ(all[i].point.values, one.point.values);
    EXPECT_EQ(all[i].point.overrides, one.point.overrides);
    EXPECT_EQ(all[i].point.error, one.point.error);
    EXPECT_EQ(all[i].ok(), i != 2);
    ASSERT_EQ(all[i].outcomes.size(), one.outcomes.size());
    for (size_t k = 0; k < one.outcomes.size(); ++k) {
      EXPECT_EQ(ToExactJson(all[i].outcomes[k].step), ToExactJson(one.outcomes[k].step)) << k;
      EXPECT_EQ(all[i].outcomes[k].J, one.outcomes[k].J) << k;
      EXPECT_TRUE(one.outcomes[k].J.has_value());
      EXPECT_EQ(all[i].outcomes[k].J_diverged, one.outcomes[k].J_diverged) << k;
    }
  }
  // Through EvaluatePoints, in chunks of BestBatchWidth() points, with 1 and 2 threads.
  for (int threads : {1, 2}) {
    MonteCarloOptions o;
    o.threads = threads;
    const std::vector<DispersedResult> p = EvaluatePoints(cfg, map, mc, ks, values, o);
    ASSERT_EQ(p.size(), values.size());
    for (size_t i = 0; i < values.size(); ++i) {
      EXPECT_EQ(p[i].point.error, all[i].point.error);
      ASSERT_EQ(p[i].outcomes.size(), all[i].outcomes.size());
      EXPECT_EQ(p[i].index, i);
      for (size_t k = 0; k < p[i].outcomes.size(); ++k) {
        EXPECT_EQ(ToExactJson(p[i].outcomes[k].step), ToExactJson(all[i].outcomes[k].step));
        EXPECT_EQ(p[i].outcomes[k].J, all[i].outcomes[k].J);
        EXPECT_EQ(p[i].outcomes[k].J_diverged, all[i].outcomes[k].J_diverged);
      }
    }
  }
  EXPECT_EQ(BatchFallbacks(), fallbacks);  // the batched path did the work
}

TEST(MontecarloConfig, BadDistributionsAndPathsNameTheField) {
  auto with = [](const std::string& params) {
    return ErrorOf([&] { ReadMonteCarloParams(PaperCase({"montecarlo.parameters=" + params})); });
  };
  EXPECT_NE(with(R"([{"path": "plant.Ma", "distribution": "gauss", "mean": 0, "sigma": 1}])")
                .find("montecarlo.parameters[0].distribution"),
            std::string::npos);
  const std::string unknown =
      with(R"([{"path": "plant.V", "distribution": "uniform", "min": 200, "max": 300}])");
  EXPECT_NE(unknown.find("montecarlo.parameters[0].path"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("plant.Ma"), std::string::npos) << unknown;  // lists the valid ones
  EXPECT_NE(with(R"([{"path": "plant.Ma", "distribution": "normal", "mean": 0, "sigma": -1}])")
                .find("montecarlo.parameters[0].sigma"),
            std::string::npos);
  EXPECT_NE(with(R"([{"path": "plant.lambda", "distribution": "loguniform", "min": 0, "max": 2}])")
                .find("montecarlo.parameters[0].min"),
            std::string::npos);
  EXPECT_NE(with(R"([{"path": "plant.Ma", "distribution": "uniform", "min": 1, "max": 0}])")
                .find("montecarlo.parameters[0].min"),
            std::string::npos);
  // A key of another distribution.
  EXPECT_NE(with(R"([{"path": "plant.Ma", "distribution": "uniform", "min": 0, "max": 1,)"
                 R"( "sigma": 1}])")
                .find("montecarlo.parameters[0].sigma"),
            std::string::npos);
  // A support that reaches values the case refuses (lambda <= 0, a negative delay).
  const std::string lambda =
      with(R"([{"path": "plant.lambda", "distribution": "uniform", "min": -0.5, "max": 2}])");
  EXPECT_NE(lambda.find("montecarlo.parameters[0]"), std::string::npos) << lambda;
  EXPECT_NE(lambda.find("plant.lambda"), std::string::npos) << lambda;
  EXPECT_NE(
      with(R"([{"path": "input.tau", "distribution": "normal", "mean": 0.02, "sigma": 0.01}])")
          .find("montecarlo.parameters[0]"),
      std::string::npos);
  EXPECT_NE(
      with(R"([{"path": "plant.pitch_break", "distribution": "uniform", "min": 0, "max": 1}])")
          .find("montecarlo.parameters[0].distribution"),
      std::string::npos);
  EXPECT_NE(with(R"([{"path": "plant.Ma", "distribution": "uniform", "min": -1, "max": 0},)"
                 R"( {"path": "plant.Ma", "distribution": "uniform", "min": -1, "max": 0}])")
                .find("montecarlo.parameters[1].path"),
            std::string::npos);
  // The actuator's coefficients are paths too; an index outside the array is not.
  EXPECT_EQ(with(R"([{"path": "input.actuator.den[1]", "distribution": "uniform", "min": 70,)"
                 R"( "max": 90}])"),
            "");
  EXPECT_NE(with(R"([{"path": "input.actuator.den[9]", "distribution": "uniform", "min": 70,)"
                 R"( "max": 90}])")
                .find("montecarlo.parameters[0].path"),
            std::string::npos);
  EXPECT_EQ(
      with(R"([{"path": "plant.Ma", "distribution": "normal", "mean": -0.484, "sigma": 0.2}])"),
      "");
}

}  // namespace
}  // namespace adaptune
