#pragma once
#include <string>
#include <vector>

#include "src/closed_loop.h"
#include "src/config.h"

namespace adaptune {

/// The verdict of one delayed run (MODEL.md section 12): the tuning command over the margin
/// horizon; stable if the run did not diverge and the peak |nz| of the last window is below
/// quiet_g or no larger than the peak of the window before.
struct DelayVerdict {
  double tau = 0.0;
  bool stable = false;
  bool diverged = false;
  double peak_previous = 0.0;  // g, peak |nz| over [T - 2W, T - W)
  double peak_last = 0.0;      // g, peak |nz| over [T - W, T]
};

/// The full search: tau = 0, then upward in scan_step, then bisection of the first failing
/// interval to `resolution`. `margin_s` is the largest delay found stable; if every scanned
/// delay up to max_delay is stable, `at_least` is true and margin_s = max_delay.
struct TdmResult {
  double margin_s = 0.0;
  bool at_least = false;
  std::vector<DelayVerdict> tried;  // in the order run
  int simulations() const { return static_cast<int>(tried.size()); }
  /// margin as JSON: a number, or the string ">= 2".
  Json MarginJson() const;
};

/// The plant the margin is measured on: the case's plant with pitch break per tdm.pitch_break.
PlantParams MarginPlant(const CaseConfig& cfg);

/// One delayed run of `kind` on MarginPlant.
DelayVerdict CheckDelay(const CaseConfig& cfg, ControllerKind kind, double tau);

/// The full margin search. The scan's runs are oneTBB tasks that an idle thread of the current
/// arena may take; the result is the sequential search's whatever the number of threads.
TdmResult TimeDelayMargin(const CaseConfig& cfg, ControllerKind kind);

/// The tuner's cheaper question: is the loop stable for every scanned delay up to `required`?
/// Costs ceil(required/scan_step) + 1 runs when it is; when it is not, bisects the failing
/// interval so that the violation `required - margin_s` can be graded. Runs as TimeDelayMargin.
struct TdmCheck {
  bool satisfied = false;
  double required = 0.0;  // s
  double margin_s = 0.0;  // the margin if below `required`, else `required` (a lower bound)
  std::vector<DelayVerdict> tried;
  int simulations() const { return static_cast<int>(tried.size()); }
  /// The margin as JSON: a number when below `required`, else the string ">= required".
  Json MarginJson() const;
};
TdmCheck CheckDelayMargin(const CaseConfig& cfg, ControllerKind kind, double required);

Json ToJson(const DelayVerdict& v);
Json ToJson(const TdmResult& r);
Json ToJson(const TdmCheck& c);

}  // namespace adaptune
