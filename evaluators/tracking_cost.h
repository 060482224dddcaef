#pragma once
#include <vector>

#include "adaptune/src/command.h"
#include "adaptune/src/config.h"
#include "adaptune/src/simulator.h"

namespace adaptune {

/// The desired response of docs/model.md section 4 on one command: the nominal baseline loop's
/// nz_des, q_des, u_des, alpha_des, and the ideal control u_ideal = u_des - f(alpha_des)/Me,
/// what cancels the (true plant's) pitch break along the desired trajectory.
struct DesiredResponse {
  std::vector<double> r, nz, q, u, alpha, u_ideal;
  double max_abs_u_ideal = 0.0;
  bool diverged = false;  // the desired loop itself diverged (its signals end in NaN)
  std::string message;    // the desired run's Brief()
};

/// Runs the desired loop on the samples `r`. Deterministic and independent of the controller,
/// so a tuner computes it once per case. A desired loop that diverges (baseline gains that do
/// not stabilise the design plant) is a result: `diverged` is set and every signal is NaN from
/// the first sample the run did not reach.
DesiredResponse ComputeDesired(const CaseConfig& cfg, const std::vector<double>& r);
/// ComputeDesired for the evaluators that need a reference to track (tuning, bench): a
/// diverging desired loop is bad input, a ConfigError naming baseline.ky.
DesiredResponse RequireDesired(const CaseConfig& cfg, const std::vector<double>& r);

/// J = w_inf max|e| + w_2 rms(e) + w_u rms(u_cmd - u_ideal) / max|u_ideal|, e = nz - nz_des,
/// over every sample t = 0..T (docs/model.md section 11). Terms are reported weighted.
struct CostTerms {
  double J = 0.0;
  double linf = 0.0;     // w_inf max|e|
  double rms = 0.0;      // w_2 rms(e)
  double control = 0.0;  // w_u rms(u_cmd - u_ideal) / max|u_ideal|
  bool diverged = false;
  double survived_s = 0.0;
};

/// @param run a run recorded with at least Record::kCost on the same samples as `des`.
/// A diverged run gets J = penalty (2 - t_end / T): larger than any finite cost, lower the
/// longer it survived; its terms are those of the part that exists.
CostTerms TrackingCost(const SimulationResult& run, const DesiredResponse& des,
                       const CostParams& weights);

/// Everything in one call: the case's tuning command and horizon, desired loop included.
CostTerms TuningCost(const CaseConfig& cfg, ControllerKind kind);
/// Same with a precomputed desired response (and its command samples).
CostTerms TuningCost(const CaseConfig& cfg, ControllerKind kind, const DesiredResponse& des);

Json ToJson(const CostTerms& c);

/// What `simulate` reports of one run (its summary.json, and the Python module's summary):
/// status, message, controller, command, horizon, dt, steps, end time, the final signals, the
/// desired loop's status, and the tracking cost (null when the desired loop diverged).
Json SimulationSummary(const CaseConfig& cfg, ControllerKind kind, const CommandSpec& command,
                       double horizon, const SimulationResult& run, const DesiredResponse& des,
                       const CostTerms& cost);

}  // namespace adaptune
