#pragma once
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "adaptune/src/config.h"

namespace adaptune {

/// Step-response metrics of docs/model.md section 10 for a step of amplitude A at t0 (y = nz):
///   overshoot = max(0, max(y) - A) / A
///   rise80    = first t - t0 with y >= 0.8 A
///   settle_b  = time from t0 after which |y - A| <= b |A| holds to the end of the run.
/// A negative step is measured on -y against |A|. A metric that is never reached is +inf
/// (`risen`, `settled5`, `settled1` say so explicitly); a diverged run is its own state.
struct StepMetrics {
  bool diverged = false;
  double overshoot = 0.0;
  double rise80_s = std::numeric_limits<double>::infinity();
  double settle5_s = std::numeric_limits<double>::infinity();
  double settle1_s = std::numeric_limits<double>::infinity();
  bool risen() const { return rise80_s < std::numeric_limits<double>::infinity(); }
  bool settled5() const { return settle5_s < std::numeric_limits<double>::infinity(); }
  bool settled1() const { return settle1_s < std::numeric_limits<double>::infinity(); }
};

/// @param t, y samples (same length, ascending t); samples before t0 are ignored.
/// @param diverged the run ended early: metrics are computed on what exists, the state is kept.
/// @throws std::invalid_argument if A == 0 or the lengths differ.
StepMetrics ComputeStepMetrics(const std::vector<double>& t, const std::vector<double>& y,
                               double t0, double amplitude, bool diverged = false);

/// Settling time for relative band `band` (0.05, 0.01), +inf if never settled.
double SettlingTime(const std::vector<double>& t, const std::vector<double>& y, double t0,
                    double amplitude, double band);

/// Handling-quality level (Table 5): 1, 2 or 3 if every metric is strictly within that level's
/// bounds, 4 for "worse than level 3" (also for a diverged run).
int HandlingQualityLevel(const StepMetrics& m, const std::array<LevelBound, 3>& bounds);

/// "1", "2", "3" or "worse than 3".
std::string LevelName(int level);

/// The step-response characteristics of python-control's `step_info` (and Matlab's
/// `stepinfo`), computed on samples of one response y(t) to a step at t = t[0] whose final
/// value is `yfinal` (the same definitions, so that results can be compared with those tools):
///   RiseTime      t(first y >= hi yfinal) - t(first y >= lo yfinal), (lo, hi) = rise_limits
///                 (comparisons made on sign(yfinal) y, so a negative step works alike), s
///   SettlingTime  t of the first sample after the last one with
///                 |y - yfinal| >= settling_threshold |yfinal|; t[0] if there is none, s
///   SettlingMin   min y from the rise's upper sample on; SettlingMax max y
///   Overshoot     100 (max sign(yfinal) y - |yfinal|) / |yfinal|, 0 if not positive, %
///   Undershoot    -100 y_u / yfinal at the minimum y_u of sign(yfinal) y if that has the
///                 opposite sign of yfinal, else 0, %
///   Peak          max |y| and PeakTime its first t; SteadyStateValue = yfinal.
/// What is never reached is NaN (RiseTime, SettlingTime, SettlingMin); a non-finite or zero
/// yfinal gives every value NaN but Peak and PeakTime (+inf), as python-control does for an
/// unstable system. Times are the t values as given (pass t - t_step for times after a step).
struct StepInfo {
  double rise_time = std::numeric_limits<double>::quiet_NaN();      // s
  double settling_time = std::numeric_limits<double>::quiet_NaN();  // s
  double settling_min = std::numeric_limits<double>::quiet_NaN();   // units of y
  double settling_max = std::numeric_limits<double>::quiet_NaN();   // units of y
  double overshoot = std::numeric_limits<double>::quiet_NaN();      // %
  double undershoot = std::numeric_limits<double>::quiet_NaN();     // %
  double peak = std::numeric_limits<double>::infinity();            // units of y
  double peak_time = std::numeric_limits<double>::infinity();       // s
  double steady_state_value = std::numeric_limits<double>::quiet_NaN();
};

/// @param rise_lo, rise_hi fractions of yfinal (python-control's RiseTimeLimits, 0.1 and 0.9).
/// @throws std::invalid_argument if the lengths differ, there are no samples, or the threshold
/// and limits are not 0 < settling_threshold, 0 <= rise_lo < rise_hi.
StepInfo ComputeStepInfo(const std::vector<double>& t, const std::vector<double>& y, double yfinal,
                         double settling_threshold = 0.02, double rise_lo = 0.1,
                         double rise_hi = 0.9);

/// Metrics as JSON; never-reached metrics are null.
Json ToJson(const StepMetrics& m);

}  // namespace adaptune
