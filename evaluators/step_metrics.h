#pragma once
#include <array>
#include <limits>
#include <string>
#include <vector>

#include "src/config.h"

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

/// Metrics as JSON; never-reached metrics are null.
Json ToJson(const StepMetrics& m);

}  // namespace adaptune
