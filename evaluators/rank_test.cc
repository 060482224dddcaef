#include "adaptune/evaluators/rank_test.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <utility>

namespace adaptune {

namespace {

// Largest number of splits C(n_a + n_b, n_a) for which the exact distribution is enumerated.
constexpr std::uint64_t kExactSplitLimit = 200000;

void CheckSample(const std::vector<double>& v, const char* name) {
  if (v.empty())
    throw std::invalid_argument(std::string("MannWhitneyU: sample ") + name + " is empty");
  for (size_t i = 0; i < v.size(); ++i)
    if (std::isnan(v[i]))
      throw std::invalid_argument(std::string("MannWhitneyU: sample ") + name +
                                  " contains NaN at index " + std::to_string(i));
}

// C(n, k) if it is <= limit, otherwise some value > limit (never overflows for n < 2^40).
std::uint64_t BinomialCapped(std::uint64_t n, std::uint64_t k, std::uint64_t limit) {
  k = std::min(k, n - k);
  std::uint64_t c = 1;
  for (std::uint64_t i = 1; i <= k; ++i) {
    c = c * (n - k + i) / i;  // = C(n - k + i, i), exact
    if (c > limit) return c;
  }
  return c;
}

// Two-sided exact p-value: the fraction of all splits of `ranks2` (doubled midranks, N of them)
// into a group of m and the rest whose doubled U statistic T = S - m (m + 1) (S the group's
// doubled rank sum) deviates from its mean n_a n_b at least as much as the observed one.
double ExactPValue(const std::vector<std::int64_t>& ranks2, size_t m, std::int64_t mean2,
                   std::int64_t observed_dev2) {
  const size_t n = ranks2.size();
  const std::int64_t offset = static_cast<std::int64_t>(m) * static_cast<std::int64_t>(m + 1);
  std::vector<size_t> idx(m);
  for (size_t i = 0; i < m; ++i) idx[i] = i;
  std::uint64_t total = 0, extreme = 0;
  while (true) {
    std::int64_t s = 0;
    for (size_t i : idx) s += ranks2[i];
    ++total;
    if (std::llabs(s - offset - mean2) >= observed_dev2) ++extreme;
    // Next combination in lexicographic order.
    size_t i = m;
    while (i > 0 && idx[i - 1] == n - m + (i - 1)) --i;
    if (i == 0) break;
    ++idx[i - 1];
    for (size_t j = i; j < m; ++j) idx[j] = idx[j - 1] + 1;
  }
  return static_cast<double>(extreme) / static_cast<double>(total);
}

}  // namespace

SampleSummary Summarise(std::vector<double> values) {
  for (size_t i = 0; i < values.size(); ++i)
    if (std::isnan(values[i]))
      throw std::invalid_argument("Summarise: value at index " + std::to_string(i) + " is NaN");
  SampleSummary s;
  s.count = values.size();
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  s.min = values.front();
  s.max = values.back();
  // Halves first, so that two values near the largest double do not overflow (the same bits
  // otherwise: halving is exact).
  s.median = n % 2 == 1 ? values[n / 2] : 0.5 * values[n / 2 - 1] + 0.5 * values[n / 2];
  return s;
}

Json ToJson(const SampleSummary& s) {
  auto num = [](double v) { return std::isnan(v) ? Json(nullptr) : Json(v); };
  return Json{
      {"count", s.count}, {"median", num(s.median)}, {"min", num(s.min)}, {"max", num(s.max)}};
}

MannWhitneyResult MannWhitneyU(const std::vector<double>& a, const std::vector<double>& b) {
  CheckSample(a, "a");
  CheckSample(b, "b");
  MannWhitneyResult r;
  r.n_a = a.size();
  r.n_b = b.size();
  const size_t n = r.n_a + r.n_b;

  // Pool and sort; the doubled midrank of a tie group at sorted positions first..last
  // (0-based) is (first + 1) + (last + 1), an integer.
  std::vector<std::pair<double, bool>> pooled;  // (value, from a)
  pooled.reserve(n);
  for (double v : a) pooled.emplace_back(v, true);
  for (double v : b) pooled.emplace_back(v, false);
  std::sort(pooled.begin(), pooled.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::int64_t> ranks2(n);
  double tie_sum = 0.0;  // sum of t^3 - t over tie groups
  size_t groups = 0;
  std::int64_t rank_sum2_a = 0;
  for (size_t first = 0; first < n;) {
    size_t last = first;
    while (last + 1 < n && pooled[last + 1].first == pooled[first].first) ++last;
    const std::int64_t r2 = static_cast<std::int64_t>(first + last + 2);
    for (size_t k = first; k <= last; ++k) {
      ranks2[k] = r2;
      if (pooled[k].second) rank_sum2_a += r2;
    }
    const double t = static_cast<double>(last - first + 1);
    tie_sum += t * t * t - t;
    ++groups;
    first = last + 1;
  }

  const std::int64_t na = static_cast<std::int64_t>(r.n_a);
  const std::int64_t nb = static_cast<std::int64_t>(r.n_b);
  const std::int64_t nab = na * nb;
  const std::int64_t u2_a = rank_sum2_a - na * (na + 1);  // 2 u_a, an integer
  r.u_a = 0.5 * static_cast<double>(u2_a);
  r.u_b = static_cast<double>(nab) - r.u_a;
  r.direction = r.u_a < r.u_b ? -1 : (r.u_a > r.u_b ? +1 : 0);

  const bool exact = BinomialCapped(n, r.n_a, kExactSplitLimit) <= kExactSplitLimit;
  r.method = exact ? "exact" : "normal";
  if (groups == 1) {
    r.p_value = 1.0;
    return r;
  }
  if (exact) {
    // The deviation |U - n_a n_b / 2| has the same distribution for either sample, so split
    // off the smaller one (fewer nested indices).
    const size_t m = std::min(r.n_a, r.n_b);
    r.p_value = ExactPValue(ranks2, m, nab, std::llabs(u2_a - nab));
    return r;
  }
  const double dn = static_cast<double>(n);
  const double var = static_cast<double>(nab) / 12.0 * ((dn + 1.0) - tie_sum / (dn * (dn - 1.0)));
  if (!(var > 0.0)) {
    r.p_value = 1.0;
    return r;
  }
  const double z = (std::abs(r.u_a - 0.5 * static_cast<double>(nab)) - 0.5) / std::sqrt(var);
  r.p_value = std::min(1.0, std::erfc(z / std::sqrt(2.0)));
  return r;
}

Json ToJson(const MannWhitneyResult& r) {
  return Json{{"n_a", r.n_a},
              {"n_b", r.n_b},
              {"u_a", r.u_a},
              {"u_b", r.u_b},
              {"p_value", r.p_value},
              {"method", r.method},
              {"direction", r.direction}};
}

}  // namespace adaptune
