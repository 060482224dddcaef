#pragma once
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// Median, minimum and maximum of a sample (median of an even count: mean of the two middle
/// values). An empty sample has count 0 and NaN statistics; so has the median of an even count
/// whose middle values are -inf and +inf.
struct SampleSummary {
  size_t count = 0;
  double median = std::numeric_limits<double>::quiet_NaN();
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
};

/// @throws std::invalid_argument if any value is NaN (the message gives its index).
SampleSummary Summarise(std::vector<double> values);

/// {"count", "median", "min", "max"}; NaN statistics are null.
Json ToJson(const SampleSummary& s);

/// Two-sided Mann-Whitney U test of sample a against sample b (Mann & Whitney 1947).
struct MannWhitneyResult {
  size_t n_a = 0;
  size_t n_b = 0;
  /// U statistic of a: the number of pairs (a_i, b_j) with a_i > b_j, a tie counting 1/2.
  double u_a = 0.0;
  /// n_a n_b - u_a.
  double u_b = 0.0;
  /// Two-sided p-value.
  double p_value = 1.0;
  /// "exact": permutation distribution of the midrank sum over all splits of the pooled
  /// sample (exact with ties); "normal": normal approximation with tie-corrected variance and
  /// continuity correction 0.5.
  std::string method;
  /// Which sample tends to be smaller: -1 a (u_a < u_b), +1 b (u_a > u_b), 0 neither.
  int direction = 0;
};

/// Exact when C(n_a + n_b, n_a) <= 2e5: every split of the pooled midranks into groups of
/// n_a and n_b is enumerated and p = P(|U - n_a n_b / 2| >= |u_a - n_a n_b / 2|). The
/// comparison is done on doubled midranks, which are integers, so it is exact (no float
/// tolerance is needed). Otherwise the normal approximation with the tie-corrected variance
///   n_a n_b / 12 ((N + 1) - sum(t^3 - t) / (N (N - 1))),  N = n_a + n_b,
/// t the size of each group of tied values, and continuity correction 0.5 (p capped at 1).
/// If every pooled value is equal, p = 1 (either method).
/// @throws std::invalid_argument if a or b is empty or contains NaN.
MannWhitneyResult MannWhitneyU(const std::vector<double>& a, const std::vector<double>& b);

/// {"n_a", "n_b", "u_a", "u_b", "p_value", "method", "direction"}.
Json ToJson(const MannWhitneyResult& r);

}  // namespace adaptune
