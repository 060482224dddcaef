#include "adaptune/evaluators/step_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace adaptune {

double SettlingTime(const std::vector<double>& t, const std::vector<double>& y, double t0,
                    double amplitude, double band) {
  if (t.empty()) return std::numeric_limits<double>::infinity();
  const double tol = band * std::abs(amplitude);
  // Walk backwards: the settling time is the first sample of the final in-band stretch.
  long k = static_cast<long>(t.size()) - 1;
  if (std::abs(y[k] - amplitude) > tol) return std::numeric_limits<double>::infinity();
  while (k > 0 && t[k - 1] >= t0 && std::abs(y[k - 1] - amplitude) <= tol) --k;
  if (t[k] < t0) return 0.0;
  return t[k] - t0;
}

StepMetrics ComputeStepMetrics(const std::vector<double>& t, const std::vector<double>& y,
                               double t0, double amplitude, bool diverged) {
  if (amplitude == 0.0) throw std::invalid_argument("step amplitude must be non-zero");
  if (t.size() != y.size()) throw std::invalid_argument("t and y lengths differ");
  StepMetrics m;
  m.diverged = diverged;
  const double sign = amplitude > 0 ? 1.0 : -1.0;
  const double a = std::abs(amplitude);
  double peak = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t0) continue;
    const double v = sign * y[i];
    peak = std::max(peak, v);
    if (!m.risen() && v >= 0.8 * a) m.rise80_s = t[i] - t0;
  }
  m.overshoot = peak > a ? (peak - a) / a : 0.0;
  m.settle5_s = SettlingTime(t, y, t0, amplitude, 0.05);
  m.settle1_s = SettlingTime(t, y, t0, amplitude, 0.01);
  return m;
}

StepInfo ComputeStepInfo(const std::vector<double>& t, const std::vector<double>& y, double yfinal,
                         double settling_threshold, double rise_lo, double rise_hi) {
  if (t.size() != y.size()) throw std::invalid_argument("t and y lengths differ");
  if (t.empty()) throw std::invalid_argument("step info needs at least one sample");
  if (!(settling_threshold > 0.0)) throw std::invalid_argument("settling threshold must be > 0");
  if (!(rise_lo >= 0.0 && rise_lo < rise_hi))
    throw std::invalid_argument("rise-time limits must satisfy 0 <= low < high");
  StepInfo s;
  if (!std::isfinite(yfinal) || yfinal == 0.0) return s;
  const size_t n = t.size();
  const double sign = yfinal > 0.0 ? 1.0 : -1.0;
  s.steady_state_value = yfinal;
  // Peak: the first sample of largest |y|.
  size_t ipeak = 0;
  for (size_t i = 1; i < n; ++i)
    if (std::abs(y[i]) > std::abs(y[ipeak])) ipeak = i;
  s.peak = std::abs(y[ipeak]);
  s.peak_time = t[ipeak];
  // Settling: after the last sample outside the band.
  size_t settled = 0;
  for (size_t i = n; i-- > 0;)
    if (std::abs(y[i] - yfinal) >= settling_threshold * std::abs(yfinal)) {
      settled = i + 1;
      break;
    }
  if (settled < n) s.settling_time = t[settled];
  // Rise: the first samples at or past each limit.
  size_t ilo = n, ihi = n;
  for (size_t i = 0; i < n && ihi == n; ++i) {
    if (ilo == n && sign * (y[i] - rise_lo * yfinal) >= 0.0) ilo = i;
    if (sign * (y[i] - rise_hi * yfinal) >= 0.0) ihi = i;
  }
  if (ihi < n) {
    s.rise_time = t[ihi] - t[ilo];
    s.settling_min = *std::min_element(y.begin() + static_cast<long>(ihi), y.end());
  }
  s.settling_max = *std::max_element(y.begin(), y.end());
  // Overshoot and undershoot on sign(yfinal) y.
  size_t imax = 0, imin = 0;
  for (size_t i = 1; i < n; ++i) {
    if (sign * y[i] > sign * y[imax]) imax = i;
    if (sign * y[i] < sign * y[imin]) imin = i;
  }
  const double dy = std::abs(sign * y[imax]) - std::abs(yfinal);
  s.overshoot = dy > 0.0 ? std::abs(100.0 * dy / yfinal) : 0.0;
  s.undershoot = sign * y[imin] < 0.0 ? -100.0 * y[imin] / yfinal : 0.0;
  return s;
}

int HandlingQualityLevel(const StepMetrics& m, const std::array<LevelBound, 3>& bounds) {
  if (m.diverged) return 4;
  for (int i = 0; i < 3; ++i) {
    const LevelBound& b = bounds[i];
    if (m.overshoot < b.overshoot && m.rise80_s < b.rise80_s && m.settle5_s < b.settle5_s &&
        m.settle1_s < b.settle1_s)
      return i + 1;
  }
  return 4;
}

std::string LevelName(int level) {
  return level >= 1 && level <= 3 ? std::to_string(level) : std::string("worse than 3");
}

Json ToJson(const StepMetrics& m) {
  auto num = [](double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); };
  return Json{{"diverged", m.diverged},        {"overshoot", m.overshoot},
              {"rise80_s", num(m.rise80_s)},   {"settle5_s", num(m.settle5_s)},
              {"settle1_s", num(m.settle1_s)}, {"risen", m.risen()},
              {"settled5", m.settled5()},      {"settled1", m.settled1()}};
}

}  // namespace adaptune
