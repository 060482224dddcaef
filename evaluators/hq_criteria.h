#pragma once
#include <complex>
#include <string>
#include <vector>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/evaluators/loes.h"
#include "adaptune/evaluators/pitch_criteria.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"

namespace adaptune {

/// The `hq_criteria` section (configs/README.md, docs/model.md section 19): the LOES fit's
/// settings, the Category A level boundaries of MIL-STD-1797A / MIL-HDBK-1797 and Gibson (the
/// handbook's data, required: the code has none of its own) and the dropback pulse.
struct HqParams {
  std::string category;  // "A": the flight-phase category the boundaries are for
  LoesFitOptions loes;
  HqLevels levels;
  double hold_s = 0.0;            // s, the pulse of the dropback run is held this long
  double after_release_s = 0.0;   // s, and the run goes on this long after its release
  double steady_tolerance = 0.0;  // fraction of q_ss (DropbackResult::steady)
};

/// Reads and validates `cfg.hq_criteria`. @throws ConfigError naming the field (a missing
/// section or key included).
HqParams ReadHqParams(const CaseConfig& cfg);
/// The pulse run (map.step_time + hold_s + after_release_s) within sim.max_steps.
/// @throws ConfigError naming the three keys.
void CheckPulseRun(const CaseConfig& cfg, const HqParams& hp, const MapParams& mp);
Json ToJson(const HqParams& p);

/// n/alpha of the short-period model (src/plant.h), the Ze term neglected as usual:
/// nz = -(V/g) Za alpha, so n/alpha = (V/g)(-Za) in g/rad (18.21 g/rad in the paper case).
double LoadFactorPerAlpha(const PlantParams& plant);

/// One loop's handling-qualities criteria: its chirp run (frf section) gives q/r and nz/r, the
/// LOES fits and theta/r = (q/r) / (j omega) for the bandwidth; its pulse run (the map's step
/// held for hold_s, then released) gives the dropback and the pitch-rate overshoot.
struct HqEvaluation {
  ControllerKind kind = ControllerKind::kBaseline;
  double delay_s = 0.0;  // the pure delay input.tau of the loop
  std::string label;     // what the delay is, e.g. "nominal" or "HQ delay margin level 2"
  bool chirp_run = false, pulse_run = false;  // which parts were evaluated
  // Frequency domain: the trusted points (coherence >= frf.coherence_min), NaN elsewhere.
  SimStatus chirp_status = SimStatus::kOk;
  std::string chirp_message;
  std::vector<double> omega;
  std::vector<std::complex<double>> q_r, nz_r;
  std::vector<double> theta_db, theta_deg;  // theta/r, phase on the desired loop's branch
  LoesFit loes_q, loes_nz;
  // The mismatch H / LOES of each fit against the MUAD envelopes (frf.muad), which bound the
  // dynamics a LOES may leave out unnoticed (Wood and Hodgkinson; MIL-HDBK-1797).
  std::vector<MuadExcursion> muad_q, muad_nz;
  double n_alpha = 0.0;          // g/rad of the loop's truth plant
  double cap = 0.0;              // omega_sp^2 / (n/alpha), 1/(g s^2)
  double dropback_loes_s = 0.0;  // T_theta2 - 2 zeta_sp / omega_sp - tau_e of the q/r LOES
  BandwidthResult bandwidth;
  // Time domain.
  SimStatus pulse_status = SimStatus::kOk;
  std::string pulse_message;
  DropbackResult dropback;
  LevelVerdict cap_level, tau_e_level, bandwidth_level, dropback_level;
  std::string Brief() const;
};

/// Evaluates `loop` (its kind, truth plant and delay as built) on the chirp and/or the pulse:
/// the pulse is the map's step (map.step_time, map.step_amplitude) released after hold_s. The
/// chirp is the frf section's, on the same loop. `truth` gives n/alpha.
HqEvaluation EvaluateHq(const CaseConfig& cfg, const HqParams& hp, const FrfParams& fp,
                        const MapParams& mp, const ClosedLoop& loop, const PlantParams& truth,
                        bool chirp, bool pulse);

/// The level and the value of one criterion in an evaluation.
CriterionOutcome OutcomeOf(const HqEvaluation& e, HqCriterion c);

/// Each item's controller with its pure delay on the map's nominal truth plant (the case's plant
/// with map.pitch_break), chirp and pulse, in parallel over the items with oneTBB; each
/// evaluation is serial, so the numbers do not depend on the thread count.
/// @throws ConfigError if the frf or map section is invalid or the pulse run too long.
struct HqStudyItem {
  ControllerKind kind;
  double delay_s;
  std::string label;
};
std::vector<HqEvaluation> HqStudy(const CaseConfig& cfg, const HqParams& hp,
                                  const std::vector<HqStudyItem>& items);

/// Everything of one evaluation: `loes` (q/r, with the keys omega_sp_rad_s,
/// zeta_sp, tau_e_s, one_over_T_theta2, fit_cost), `loes_nz`, `criteria.{cap, tau_e,
/// bandwidth, dropback}` (value and level each), the runs' status.
Json ToJson(const HqEvaluation& e);

}  // namespace adaptune
