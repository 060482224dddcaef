#pragma once
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"

namespace adaptune {

/// The verdict of one delayed run (docs/model.md section 12, version 2): the tuning command over
/// tdm.horizon on MarginPlant; stable iff the run did not diverge and the peak |nz| over
/// tdm.last_window is below tdm.quiet_g or no larger than the peak over tdm.first_window, i.e.
/// the response has not grown between the two windows.
struct DelayVerdict {
  double tau = 0.0;
  bool stable = false;
  bool diverged = false;
  double peak_first = 0.0;  // g, peak |nz| over tdm.first_window
  double peak_last = 0.0;   // g, peak |nz| over tdm.last_window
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

/// The plant the margin is measured on: the case's plant with pitch break per tdm.pitch_break
/// (the desired loop: DesiredPlant).
PlantParams MarginPlant(const CaseConfig& cfg, ControllerKind kind = ControllerKind::kBaseline);

/// The delays k * step for k = 0..n-1, each rounded to 1e-12 s so that 0.3 is 0.3 and not
/// 0.30000000000000004 (what k * step gives in binary).
std::vector<double> DelayGrid(double step, int n);

/// One delayed run of `kind` on MarginPlant.
DelayVerdict CheckDelay(const CaseConfig& cfg, ControllerKind kind, double tau);
/// CheckDelay of each of `taus`, in order, as lanes of the batched kernel (SimulateBatch: the
/// same bits); with `stop_at_unstable`, cut after the first unstable delay. If any run throws,
/// the delays are run one by one, so that what is thrown is what the sequential loop throws.
std::vector<DelayVerdict> CheckDelays(const CaseConfig& cfg, ControllerKind kind,
                                      const std::vector<double>& taus, bool stop_at_unstable);

/// The full margin search. The scan runs in chunks of BestBatchWidth() consecutive delays, each
/// the lanes of one batched kernel (CheckDelays: the single runs' bits); the chunks are oneTBB
/// tasks that an idle thread of the current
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

/// CheckDelayMargin(cfgs[i], kind, required) of every case, and TimeDelayMargin(cfgs[i], kind):
/// the same results, bit for bit, with the runs of all the cases (a tuner generation's
/// individuals) sharing the batched kernel's lanes. Round by round, every case still scanning
/// runs its next BestBatchWidth() scan delays (what it runs past its first unstable delay is
/// dropped, as the single search's chunked scan drops it), and every case still bisecting its
/// next midpoint; a round's kernels are oneTBB tasks of the current arena (SimulateInTasks).
/// Cases that differ in sim.dt, sim.divergence_nz or tdm.horizon, or a run that throws, make
/// it search the cases one by one, so that what is thrown is what the single search throws.
std::vector<TdmCheck> CheckDelayMargins(const std::vector<CaseConfig>& cfgs, ControllerKind kind,
                                        double required);
std::vector<TdmResult> TimeDelayMargins(const std::vector<CaseConfig>& cfgs, ControllerKind kind);

/// At most this many delays in a strip (each a full margin-horizon run).
inline constexpr long kMaxStripPoints = 100000;
/// Parses a strip `MIN:MAX:N`: N delays from MIN to MAX (both included, 0 <= MIN < MAX <=
/// max_delay, 2 <= N <= kMaxStripPoints), each rounded to 1e-12 s.
/// @throws ConfigError naming `field`.
std::vector<double> ParseDelayStrip(const std::string& spec, double max_delay,
                                    const std::string& field);

/// Every delay of `taus` (no early stop), in order: the stability strip, which shows pockets of
/// instability that a scan steps over. Runs in chunks of BestBatchWidth() delays, each chunk
/// the lanes of one batched kernel (CheckDelays) and a oneTBB task of the current arena.
std::vector<DelayVerdict> StabilityStrip(const CaseConfig& cfg, ControllerKind kind,
                                         const std::vector<double>& taus);

/// The grid check of the tuner's verification: every delay k * grid, k = 0..ceil(required /
/// grid) (the last one cut to `required`), stops at the first unstable one.
struct GridCheck {
  double grid_s = 0.0;
  double required_s = 0.0;
  bool passed = false;
  std::optional<double> first_unstable_s;
  int runs = 0;
};
GridCheck CheckDelayGrid(const CaseConfig& cfg, ControllerKind kind, double required, double grid);

/// The handling-qualities delay margin (docs/model.md section 12, version 2): for each level L of
/// Table 5, the largest tau of the grid k * tdm.hq_grid such that the map's step (map section:
/// step time and amplitude, 30 s after it, map.pitch_break) on the nominal plant keeps level L
/// or better for every grid delay in [0, tau]. `margin_s[L-1]` is empty when the level is not
/// reached even without delay; `at_least[L-1]` when every grid delay up to tdm.max_delay
/// keeps it. The scan stops at the first delay worse than level 3.
struct HqDelayMargin {
  double grid_s = 0.0;
  std::array<std::optional<double>, 3> margin_s;
  std::array<bool, 3> at_least{false, false, false};
  std::vector<double> taus;  // the delays run, ascending
  std::vector<int> levels;   // the level at each (4: worse than level 3)
  int simulations() const { return static_cast<int>(taus.size()); }
  /// {"level_1": s | ">= 2" | null, "level_2": ..., "level_3": ...}
  Json MarginJson() const;
};
HqDelayMargin HqDelayMargins(const CaseConfig& cfg, ControllerKind kind);

Json ToJson(const DelayVerdict& v);
Json ToJson(const TdmResult& r);
Json ToJson(const TdmCheck& c);
Json ToJson(const GridCheck& g);
Json ToJson(const HqDelayMargin& h);

}  // namespace adaptune
