// Mann-Whitney U test and sample summaries against known answers: hand-counted and published
// (scipy.stats.mannwhitneyu) p-values, and brute-force references written here from the
// definitions (U by pair counting, the exact p by enumerating every split of the pooled sample),
// which share no code with the library's midrank implementation.
#include "adaptune/evaluators/rank_test.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace adaptune {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// U of a by its definition: pairs with a_i > b_j, ties counting 1/2.
double PairCountU(const std::vector<double>& a, const std::vector<double>& b) {
  double u = 0.0;
  for (double x : a)
    for (double y : b) u += x > y ? 1.0 : (x == y ? 0.5 : 0.0);
  return u;
}

// Exact two-sided p by brute force: every way of drawing n_a of the pooled values as "a",
// U by pair counting, p = P(|U - n_a n_b / 2| >= |U_obs - n_a n_b / 2|) (1e-9 tolerance).
double BruteForceExactP(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> pooled = a;
  pooled.insert(pooled.end(), b.begin(), b.end());
  const size_t n = pooled.size(), na = a.size();
  const double mean = 0.5 * static_cast<double>(a.size() * b.size());
  const double observed = std::abs(PairCountU(a, b) - mean);
  std::vector<bool> in_a(n, false);
  std::uint64_t total = 0, extreme = 0;
  std::function<void(size_t, size_t)> rec = [&](size_t pos, size_t chosen) {
    if (chosen == na) {
      std::vector<double> xa, xb;
      for (size_t i = 0; i < n; ++i) (in_a[i] ? xa : xb).push_back(pooled[i]);
      ++total;
      if (std::abs(PairCountU(xa, xb) - mean) >= observed - 1e-9 * (1.0 + mean)) ++extreme;
      return;
    }
    if (n - pos < na - chosen) return;
    in_a[pos] = true;
    rec(pos + 1, chosen + 1);
    in_a[pos] = false;
    rec(pos + 1, chosen);
  };
  rec(0, 0);
  return static_cast<double>(extreme) / static_cast<double>(total);
}

// Exact two-sided p without ties from the classical recurrence on the null distribution of U:
// the largest pooled value is either in a (adding n_b to U) or in b.
double NoTiesExactP(size_t na, size_t nb, double u_a) {
  // f[i][j] = counts of U for sizes (i, j), indexed by U.
  std::vector<std::vector<std::vector<double>>> f(na + 1, std::vector<std::vector<double>>(nb + 1));
  for (size_t i = 0; i <= na; ++i)
    for (size_t j = 0; j <= nb; ++j) {
      f[i][j].assign(i * j + 1, 0.0);
      if (i == 0 || j == 0) {
        f[i][j][0] = 1.0;
        continue;
      }
      for (size_t u = 0; u <= i * j; ++u) {
        if (u >= j && u - j < f[i - 1][j].size()) f[i][j][u] += f[i - 1][j][u - j];
        if (u < f[i][j - 1].size()) f[i][j][u] += f[i][j - 1][u];
      }
    }
  const double mean = 0.5 * static_cast<double>(na * nb);
  const double observed = std::abs(u_a - mean);
  double total = 0.0, extreme = 0.0;
  for (size_t u = 0; u < f[na][nb].size(); ++u) {
    total += f[na][nb][u];
    if (std::abs(static_cast<double>(u) - mean) >= observed - 1e-9) extreme += f[na][nb][u];
  }
  return extreme / total;
}

// Normal approximation as scipy.stats.mannwhitneyu(method="asymptotic") defines it:
// z = (|U - mu| - 0.5) / sigma, sigma^2 = n_a n_b / 12 ((N + 1) - sum(t^3 - t) / (N (N - 1))),
// p = min(1, 2 (1 - Phi(z))).
double NormalReferenceP(const std::vector<double>& a, const std::vector<double>& b) {
  std::map<double, int> ties;
  for (double v : a) ++ties[v];
  for (double v : b) ++ties[v];
  double tie_sum = 0.0;
  for (const auto& [v, t] : ties) tie_sum += static_cast<double>(t) * t * t - t;
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  const double n = na + nb;
  const double mu = na * nb / 2.0;
  const double sigma = std::sqrt(na * nb / 12.0 * ((n + 1.0) - tie_sum / (n * (n - 1.0))));
  const double z = (std::abs(PairCountU(a, b) - mu) - 0.5) / sigma;
  return std::min(1.0, std::erfc(z / std::sqrt(2.0)));
}

// The message of the std::invalid_argument thrown by f, or "" if none was thrown.
std::string InvalidArgumentMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::vector<double> Range(double from, size_t count, double step = 1.0) {
  std::vector<double> v;
  for (size_t i = 0; i < count; ++i) v.push_back(from + step * static_cast<double>(i));
  return v;
}

TEST(MannWhitneyU, CompleteSeparationFiveVsFive) {
  // scipy: mannwhitneyu([1..5], [6..10], method="exact") -> U = 0, p = 0.007936507936507936.
  const MannWhitneyResult r = MannWhitneyU({1, 2, 3, 4, 5}, {6, 7, 8, 9, 10});
  EXPECT_EQ(r.n_a, 5u);
  EXPECT_EQ(r.n_b, 5u);
  EXPECT_EQ(r.u_a, 0.0);
  EXPECT_EQ(r.u_b, 25.0);
  EXPECT_EQ(r.method, "exact");
  EXPECT_EQ(r.direction, -1);
  EXPECT_NEAR(r.p_value, 2.0 / 252.0, 1e-15);  // only the two fully separated splits of 252
  EXPECT_NEAR(r.p_value, 0.007936507936507936, 1e-15);
}

TEST(MannWhitneyU, TwoVsTwoCanNeverReachFivePercent) {
  const MannWhitneyResult r = MannWhitneyU({1, 2}, {3, 4});
  EXPECT_EQ(r.u_a, 0.0);
  EXPECT_NEAR(r.p_value, 2.0 / 6.0, 1e-15);
  // Every ordering of two against two: the smallest possible p is 1/3.
  const std::vector<std::vector<double>> as = {{1, 2}, {1, 3}, {1, 4}, {2, 3}, {2, 4}, {3, 4}};
  for (const auto& a : as) {
    std::vector<double> b;
    for (double v : {1.0, 2.0, 3.0, 4.0})
      if (v != a[0] && v != a[1]) b.push_back(v);
    EXPECT_GE(MannWhitneyU(a, b).p_value, 1.0 / 3.0 - 1e-15);
  }
}

TEST(MannWhitneyU, InterleavedFiveVsFive) {
  // U_a = 0 + 1 + 2 + 3 + 4 = 10 (mean 12.5). P(U <= 10) for 5 vs 5 is
  // (1+1+2+3+5+7+9+11+14+16+18)/252 = 87/252, so p = 174/252; scipy gives 0.6904761904761905.
  const std::vector<double> a = {1, 3, 5, 7, 9}, b = {2, 4, 6, 8, 10};
  const MannWhitneyResult r = MannWhitneyU(a, b);
  EXPECT_EQ(r.u_a, 10.0);
  EXPECT_EQ(r.u_b, 15.0);
  EXPECT_EQ(r.direction, -1);
  EXPECT_NEAR(r.p_value, 174.0 / 252.0, 1e-15);
  EXPECT_NEAR(r.p_value, 0.6904761904761905, 1e-15);
  EXPECT_NEAR(BruteForceExactP(a, b), 174.0 / 252.0, 1e-15);  // the reference agrees too
}

TEST(MannWhitneyU, ScipyDocumentationExample) {
  // scipy.stats.mannwhitneyu docs: males vs females, U1 = 17, exact p = 0.1111111111111111
  // (= 14/126).
  const std::vector<double> males = {19, 22, 16, 29, 24}, females = {20, 11, 17, 12};
  const MannWhitneyResult r = MannWhitneyU(males, females);
  EXPECT_EQ(r.u_a, 17.0);
  EXPECT_EQ(r.u_b, 3.0);
  EXPECT_EQ(r.direction, +1);
  EXPECT_EQ(r.method, "exact");
  EXPECT_NEAR(r.p_value, 14.0 / 126.0, 1e-15);
  EXPECT_NEAR(r.p_value, 0.1111111111111111, 1e-15);
}

TEST(MannWhitneyU, TiesHandCounted) {
  // Pooled 1, 2, 2, 3 has midranks 1, 2.5, 2.5, 4. The six splits give U_a =
  // 0.5, 0.5 ({1, 2.5} twice), 2 ({1, 4}), 2 ({2.5, 2.5}), 3.5, 3.5 ({2.5, 4} twice); mean 2.
  // Observed U_a = 0.5, |dev| = 1.5, reached by 4 of 6 splits: p = 2/3. (Breaking the tie
  // arbitrarily would give U_a = 0 and p = 1/3 instead.)
  const MannWhitneyResult r = MannWhitneyU({1, 2}, {2, 3});
  EXPECT_EQ(r.u_a, 0.5);
  EXPECT_EQ(r.u_b, 3.5);
  EXPECT_EQ(r.direction, -1);
  EXPECT_NEAR(r.p_value, 2.0 / 3.0, 1e-15);
}

TEST(MannWhitneyU, ExactAgreesWithBruteForceWithAndWithoutTies) {
  struct Case {
    std::vector<double> a, b;
  };
  const std::vector<Case> cases = {
      {{1, 2, 2, 3, 5}, {2, 3, 3, 4, 6}},
      {{0.5, 0.5, 0.5}, {0.5, 1.0, 1.0, 2.0, 0.5, 3.0}},
      {{4, 4, 4, 4}, {1, 4, 7}},
      {{1.25, -3.0, 7.5, 2.0, 2.0, 9.0, 0.0}, {2.0, 2.0, 8.0, -1.0, 7.5}},
      {{10, 20, 30}, {15, 25, 35, 45, 55, 65, 75, 85, 95}},
      {{3.1, 2.7, 3.3, 2.9, 3.0, 3.2}, {2.4, 2.6, 2.9, 2.5, 2.7, 2.8}},
      // 10 vs 10 (184756 splits) with heavy ties: J rounded to one decimal.
      {{1.2, 1.3, 1.3, 1.5, 1.1, 1.4, 1.3, 1.6, 1.2, 1.3},
       {1.3, 1.5, 1.4, 1.6, 1.6, 1.7, 1.4, 1.5, 1.8, 1.3}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(::testing::Message() << "n_a = " << c.a.size() << ", n_b = " << c.b.size());
    const MannWhitneyResult r = MannWhitneyU(c.a, c.b);
    EXPECT_EQ(r.method, "exact");
    EXPECT_EQ(r.u_a, PairCountU(c.a, c.b));
    EXPECT_EQ(r.u_b, PairCountU(c.b, c.a));
    EXPECT_NEAR(r.p_value, BruteForceExactP(c.a, c.b), 1e-12);
  }
}

TEST(MannWhitneyU, SwappingSamplesSwapsUAndDirectionKeepsP) {
  const std::vector<double> a = {1.2, 1.3, 1.3, 1.5, 1.1, 1.4, 1.3};
  const std::vector<double> b = {1.3, 1.5, 1.4, 1.6, 1.6, 1.7};
  const MannWhitneyResult ab = MannWhitneyU(a, b), ba = MannWhitneyU(b, a);
  EXPECT_EQ(ab.direction, -1);
  EXPECT_EQ(ba.direction, +1);
  EXPECT_EQ(ab.u_a, ba.u_b);
  EXPECT_EQ(ab.u_b, ba.u_a);
  EXPECT_EQ(ab.n_a, ba.n_b);
  EXPECT_DOUBLE_EQ(ab.p_value, ba.p_value);
  EXPECT_LT(ab.p_value, 1.0);
  // Normal branch as well (15 vs 17 > 2e5 splits).
  const std::vector<double> c = Range(0.0, 15, 0.5), d = Range(2.25, 17, 0.5);
  const MannWhitneyResult cd = MannWhitneyU(c, d), dc = MannWhitneyU(d, c);
  EXPECT_EQ(cd.method, "normal");
  EXPECT_EQ(cd.direction, -1);
  EXPECT_EQ(dc.direction, +1);
  EXPECT_EQ(cd.u_a, dc.u_b);
  EXPECT_DOUBLE_EQ(cd.p_value, dc.p_value);
}

TEST(MannWhitneyU, EqualUGivesDirectionZero) {
  const MannWhitneyResult r = MannWhitneyU({1, 4}, {2, 3});
  EXPECT_EQ(r.u_a, 2.0);
  EXPECT_EQ(r.u_b, 2.0);
  EXPECT_EQ(r.direction, 0);
  EXPECT_DOUBLE_EQ(r.p_value, 1.0);
}

TEST(MannWhitneyU, ExactOnlyUpToTwoHundredThousandSplits) {
  // C(20, 10) = 184756 <= 2e5: exact; C(21, 10) = 352716: normal.
  EXPECT_EQ(MannWhitneyU(Range(0, 10), Range(0.5, 10)).method, "exact");
  EXPECT_EQ(MannWhitneyU(Range(0, 10), Range(0.5, 11)).method, "normal");
  // C(632, 2) = 199396 exact, C(633, 2) = 200028 normal.
  EXPECT_EQ(MannWhitneyU(Range(0, 2), Range(0.5, 630)).method, "exact");
  EXPECT_EQ(MannWhitneyU(Range(0, 2), Range(0.5, 631)).method, "normal");
}

TEST(MannWhitneyU, OneAgainstManyExact) {
  // n_a = 1: U_a is uniform on 0..999 under H0; the lowest value is one of the 2 extremes.
  const MannWhitneyResult r = MannWhitneyU({0.0}, Range(1, 999));
  EXPECT_EQ(r.method, "exact");
  EXPECT_EQ(r.u_a, 0.0);
  EXPECT_NEAR(r.p_value, 2.0 / 1000.0, 1e-15);
  // The middle value: |U - 499.5| >= 0.5 always, p = 1.
  std::vector<double> b = Range(1, 499);
  for (double v : Range(501, 500)) b.push_back(v);
  EXPECT_NEAR(MannWhitneyU({500.0}, b).p_value, 1.0, 1e-15);
}

TEST(MannWhitneyU, TwentySplitsExactIsFast) {
  const std::vector<double> a = {1.2, 1.3, 1.3, 1.5, 1.1, 1.4, 1.3, 1.6, 1.2, 1.3};
  const std::vector<double> b = {1.3, 1.5, 1.4, 1.6, 1.6, 1.7, 1.4, 1.5, 1.8, 1.3};
  const auto t0 = std::chrono::steady_clock::now();
  const MannWhitneyResult r = MannWhitneyU(a, b);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.method, "exact");
  EXPECT_LT(s, 1.0);
  // Deterministic: the same answer on a second call.
  EXPECT_EQ(MannWhitneyU(a, b).p_value, r.p_value);
}

TEST(MannWhitneyU, NormalReferenceFormulaMatchesScipy) {
  // Validates the in-test formula against published values before it is used as a reference.
  // scipy docs: mannwhitneyu(males, females, method="asymptotic").pvalue = 0.11134688653314041.
  EXPECT_NEAR(NormalReferenceP({19, 22, 16, 29, 24}, {20, 11, 17, 12}), 0.11134688653314041, 1e-15);
  // scipy 1.10.1, method="asymptotic", with ties: 0.0067287982985608195.
  EXPECT_NEAR(NormalReferenceP({1, 1, 2, 2, 2, 3, 4, 4, 5, 6, 6, 6, 7, 8, 9},
                               {3, 4, 4, 5, 6, 7, 7, 8, 8, 8, 9, 9, 10, 10, 11}),
              0.0067287982985608195, 1e-15);
}

TEST(MannWhitneyU, NormalBranchFifteenVsFifteenShift) {
  // a = 0..14, b = 3.5..17.5: U_a = sum_{i=4}^{14} (i - 3) = 66 of 225 (no ties).
  const std::vector<double> a = Range(0, 15), b = Range(3.5, 15);
  const MannWhitneyResult r = MannWhitneyU(a, b);
  EXPECT_EQ(r.method, "normal");  // C(30, 15) = 155117520 splits
  EXPECT_EQ(r.u_a, 66.0);
  EXPECT_EQ(r.u_b, 159.0);
  EXPECT_EQ(r.direction, -1);
  EXPECT_NEAR(r.p_value, NormalReferenceP(a, b), 1e-12);
  EXPECT_NEAR(r.p_value, 0.05639236422683157, 1e-12);  // scipy 1.10.1, method="asymptotic"
  // Close to the exact value (scipy method="exact": 0.05552963972090322).
  const double exact = NoTiesExactP(15, 15, 66.0);
  EXPECT_NEAR(exact, 0.05552963972090322, 1e-12);
  EXPECT_NEAR(r.p_value, exact, 0.01);
}

TEST(MannWhitneyU, NormalBranchWithTiesUsesTieCorrection) {
  const std::vector<double> a = {1, 1, 2, 2, 2, 3, 4, 4, 5, 6, 6, 6, 7, 8, 9};
  const std::vector<double> b = {3, 4, 4, 5, 6, 7, 7, 8, 8, 8, 9, 9, 10, 10, 11};
  const MannWhitneyResult r = MannWhitneyU(a, b);
  EXPECT_EQ(r.method, "normal");
  EXPECT_EQ(r.u_a, 47.0);  // scipy statistic
  EXPECT_NEAR(r.p_value, NormalReferenceP(a, b), 1e-12);
  EXPECT_NEAR(r.p_value, 0.0067287982985608195, 1e-12);
}

TEST(MannWhitneyU, NormalBranchNearCentreCapsAtOne) {
  // |U - mu| < 0.5 would give z < 0 and 2 (1 - Phi(z)) > 1: p is capped at 1.
  const std::vector<double> a = Range(0, 16, 2.0), b = Range(1, 15, 2.0);
  const MannWhitneyResult r = MannWhitneyU(a, b);
  EXPECT_EQ(r.method, "normal");
  EXPECT_LT(std::abs(r.u_a - 0.5 * 16 * 15), 0.5 + 1e-12);
  EXPECT_EQ(r.p_value, 1.0);
}

TEST(MannWhitneyU, AllEqualGivesPOne) {
  const MannWhitneyResult small = MannWhitneyU({2.5, 2.5, 2.5}, {2.5, 2.5});
  EXPECT_EQ(small.method, "exact");
  EXPECT_EQ(small.u_a, 3.0);
  EXPECT_EQ(small.direction, 0);
  EXPECT_EQ(small.p_value, 1.0);
  const MannWhitneyResult large =
      MannWhitneyU(std::vector<double>(20, 7.0), std::vector<double>(25, 7.0));
  EXPECT_EQ(large.method, "normal");  // variance 0: p = 1 rather than NaN
  EXPECT_EQ(large.u_a, 250.0);
  EXPECT_EQ(large.p_value, 1.0);
}

TEST(MannWhitneyU, EmptyOrNaNThrowsNamingTheProblem) {
  const std::string empty_a = InvalidArgumentMessage([] { MannWhitneyU({}, {1.0}); });
  EXPECT_NE(empty_a.find("sample a is empty"), std::string::npos) << empty_a;
  const std::string empty_b = InvalidArgumentMessage([] { MannWhitneyU({1.0}, {}); });
  EXPECT_NE(empty_b.find("sample b is empty"), std::string::npos) << empty_b;
  const std::string nan_a = InvalidArgumentMessage([] { MannWhitneyU({1.0, kNaN}, {1.0}); });
  EXPECT_NE(nan_a.find("sample a contains NaN at index 1"), std::string::npos) << nan_a;
  const std::string nan_b = InvalidArgumentMessage([] { MannWhitneyU({1.0}, {2.0, 3.0, kNaN}); });
  EXPECT_NE(nan_b.find("sample b contains NaN at index 2"), std::string::npos) << nan_b;
}

TEST(MannWhitneyU, ToJsonHasEveryField) {
  const Json j = ToJson(MannWhitneyU({1, 2, 3, 4, 5}, {6, 7, 8, 9, 10}));
  EXPECT_EQ(j.size(), 7u);
  EXPECT_EQ(j.at("n_a").get<size_t>(), 5u);
  EXPECT_EQ(j.at("n_b").get<size_t>(), 5u);
  EXPECT_EQ(j.at("u_a").get<double>(), 0.0);
  EXPECT_EQ(j.at("u_b").get<double>(), 25.0);
  EXPECT_NEAR(j.at("p_value").get<double>(), 2.0 / 252.0, 1e-15);
  EXPECT_EQ(j.at("method").get<std::string>(), "exact");
  EXPECT_EQ(j.at("direction").get<int>(), -1);
}

TEST(Summarise, OddCount) {
  const SampleSummary s = Summarise({5.0, -1.0, 3.0, 10.0, 4.0});
  EXPECT_EQ(s.count, 5u);
  EXPECT_EQ(s.median, 4.0);
  EXPECT_EQ(s.min, -1.0);
  EXPECT_EQ(s.max, 10.0);
}

TEST(Summarise, EvenCountTakesMeanOfMiddleTwo) {
  const SampleSummary s = Summarise({7.0, 1.0, 2.0, 100.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_EQ(s.median, 4.5);
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 100.0);
  EXPECT_EQ(Summarise({3.0, 1.0}).median, 2.0);
  // Near the largest double the mean of the middle two does not overflow.
  EXPECT_EQ(Summarise({1.5e308, 1.5e308}).median, 1.5e308);
  EXPECT_EQ(Summarise({1.7e308, 1.6e308}).median, 0.5 * 1.6e308 + 0.5 * 1.7e308);
  EXPECT_TRUE(std::isfinite(Summarise({1.7e308, 1.6e308}).median));
}

TEST(Summarise, SingleValue) {
  const SampleSummary s = Summarise({0.25});
  EXPECT_EQ(s.count, 1u);
  EXPECT_EQ(s.median, 0.25);
  EXPECT_EQ(s.min, 0.25);
  EXPECT_EQ(s.max, 0.25);
}

TEST(Summarise, EmptyGivesNaNAndNullJson) {
  const SampleSummary s = Summarise({});
  EXPECT_EQ(s.count, 0u);
  EXPECT_TRUE(std::isnan(s.median));
  EXPECT_TRUE(std::isnan(s.min));
  EXPECT_TRUE(std::isnan(s.max));
  const Json j = ToJson(s);
  EXPECT_EQ(j.at("count").get<size_t>(), 0u);
  EXPECT_TRUE(j.at("median").is_null());
  EXPECT_TRUE(j.at("min").is_null());
  EXPECT_TRUE(j.at("max").is_null());
}

TEST(Summarise, ToJsonValues) {
  const Json j = ToJson(Summarise({2.0, 8.0, 4.0}));
  EXPECT_EQ(j.size(), 4u);
  EXPECT_EQ(j.at("count").get<size_t>(), 3u);
  EXPECT_EQ(j.at("median").get<double>(), 4.0);
  EXPECT_EQ(j.at("min").get<double>(), 2.0);
  EXPECT_EQ(j.at("max").get<double>(), 8.0);
}

TEST(Summarise, NaNThrowsNamingTheIndex) {
  const std::string msg = InvalidArgumentMessage([] { Summarise({1.0, 2.0, kNaN}); });
  EXPECT_NE(msg.find("index 2 is NaN"), std::string::npos) << msg;
}

}  // namespace
}  // namespace adaptune
