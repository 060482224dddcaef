#pragma once
// The statistics of the dispersed-robustness study (docs/model.md section 20): the binomial
// proportion's exact confidence interval, the normal distribution's quantile, rank correlation.
// Written here rather than taken from a library so that every number is the same with any
// standard library (only std::log, std::exp, std::sqrt, std::lgamma and std::erfc are used).
#include <cstddef>
#include <utility>
#include <vector>

namespace adaptune {

/// The regularised incomplete beta function I_x(a, b), a, b > 0, x in [0, 1] (Lentz's continued
/// fraction, with the symmetry I_x(a, b) = 1 - I_{1-x}(b, a) where that converges faster);
/// relative accuracy about (a + b) 1e-16 (the prefactor's lgamma terms cancel: 1e-14 at
/// a + b = 200, 1e-13 at 2000, against the exact binomial sum). @throws std::invalid_argument
/// outside the domain.
double RegularizedIncompleteBeta(double a, double b, double x);

/// The p-quantile of the Beta(a, b) distribution: x with I_x(a, b) = p (bisection to the last
/// bit of x). @throws std::invalid_argument unless a, b > 0 and p in [0, 1].
double BetaQuantile(double p, double a, double b);

/// The exact (Clopper-Pearson) two-sided interval of a binomial proportion with `count`
/// successes in `trials` at confidence `confidence` (0.95 for a 95 % interval):
///   lower = BetaQuantile(alpha/2; k, n - k + 1)  (0 when k = 0),
///   upper = BetaQuantile(1 - alpha/2; k + 1, n - k)  (1 when k = n),  alpha = 1 - confidence.
/// It covers the true proportion with probability at least `confidence` for every proportion.
/// @throws std::invalid_argument unless count <= trials, trials >= 1 and 0 < confidence < 1.
std::pair<double, double> ClopperPearson(std::size_t count, std::size_t trials,
                                         double confidence = 0.95);

/// The standard normal CDF Phi(z) = erfc(-z / sqrt 2) / 2.
double NormalCdf(double z);
/// The standard normal quantile Phi^-1(p), p in (0, 1): Wichura's algorithm AS 241 (PPND16,
/// Applied Statistics 37, 1988), relative accuracy about 1e-16. ±inf at p = 0 and 1.
/// @throws std::invalid_argument for p outside [0, 1] or NaN.
double NormalQuantile(double p);

/// Ranks 1..n of `v` (ties get the mean of their ranks; +inf ranks last, NaN is refused).
/// @throws std::invalid_argument for a NaN.
std::vector<double> Ranks(const std::vector<double>& v);
/// Spearman's rank correlation of x and y (Pearson's correlation of their ranks): 0 when either
/// is constant. @throws std::invalid_argument if the lengths differ or n < 2.
double SpearmanCorrelation(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace adaptune
