#pragma once
#include <optional>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// Handling-qualities criteria of the pitch response (MIL-STD-1797A / MIL-HDBK-1797 appendix A
/// 4.2.1.2; Gibson; docs/model.md section 19), as pure functions of measured data. The level
/// boundaries are config data (`hq_criteria`, configs/README.md), none is written here.

/// Pitch-attitude bandwidth and phase delay (MIL-STD-1797A 4.2.1.2, Hoh): on theta/r,
///   omega_BW,phase = the first frequency where the phase is -135 deg (45 deg phase margin),
///   omega_180      = the first frequency where the phase is -180 deg,
///   omega_BW,gain  = the highest frequency below omega_180 where the gain is 6 dB above
///                    |theta/r(omega_180)| (6 dB gain margin),
///   omega_BW       = min(omega_BW,phase, omega_BW,gain)   (a rate response type),
///   tau_p          = -(phi(2 omega_180) + 180 deg) / (2 omega_180)   (s; phi in rad).
/// Values between grid points are interpolated linearly in log10(omega) (gain in dB, phase in
/// deg). A quantity whose crossing lies outside the data is not defined (std::nullopt) and
/// `message` says why.
struct BandwidthResult {
  std::optional<double> omega_bw_phase, omega_bw_gain, omega_bw, omega_180, phase_delay_s;
  double gain_at_180_db = 0.0;
  std::string limited_by;  // "phase" or "gain" (empty when omega_bw is not defined)
  std::string message;     // what could not be determined, empty when everything was
  bool ok() const { return omega_bw && phase_delay_s; }
};

/// @param omega ascending rad/s; gain_db and phase_deg (continuous, unwrapped) of theta/r at
/// omega; non-finite entries are skipped. @param gain_margin_db, phase_margin_deg the
/// criterion's margins (6 dB, 45 deg). @throws std::invalid_argument if the sizes differ.
BandwidthResult PitchAttitudeBandwidth(const std::vector<double>& omega,
                                       const std::vector<double>& gain_db,
                                       const std::vector<double>& phase_deg,
                                       double gain_margin_db = 6.0, double phase_margin_deg = 45.0);

/// Gibson's attitude dropback and pitch-rate overshoot from a pulse: a step of the command at
/// t_step held until t_release, then removed. With theta the integral of q from t_step,
///   q_ss      = q at the last sample before t_release (the hold must make it steady),
///   q_peak    = max q over [t_step, t_release)          -> overshoot ratio q_peak / q_ss,
///   theta_end = theta at the last sample (the attitude after the release, once settled),
///   DB        = theta(t_release) - theta_end,  reported as DB / q_ss in s:
/// positive when the attitude drops back after the release, negative when it goes on rising
/// (sluggish). After a long hold theta(t_release) lies on the steady ramp, so DB / q_ss is minus
/// the ramp's lag behind the command; for a LOES without delay it is T_theta2 - 2 zeta_sp /
/// omega_sp, the form in which MIL-HDBK-1797 quotes the criterion. Also reported: the drop from
/// the attitude's peak after the release, (max theta after t_release - theta_end) / q_ss, which
/// is what a time history shows when the attitude first overshoots and then drops back.
/// A negative pulse is measured on -q. `steady` is false when q over the last second of the
/// hold moves by more than steady_tolerance q_ss or |q| over the last second of the run exceeds
/// it (the numbers are reported regardless).
struct DropbackResult {
  bool valid = false;               // a pulse with a steady rate to measure (else only message)
  bool steady = false;              // the hold and the tail were long enough
  double q_ss = 0.0, q_peak = 0.0;  // rad/s (sign of the pulse removed)
  double q_peak_ratio = 0.0;        // q_peak / q_ss
  double theta_release = 0.0, theta_peak = 0.0, theta_end = 0.0;  // rad
  double dropback_rad = 0.0;                                      // DB
  double dropback_ratio_s = 0.0;                                  // DB / q_ss
  double peak_drop_ratio_s = 0.0;  // (theta_peak - theta_end) / q_ss >= 0
  std::string message;
};

/// @param t ascending s, q rad/s (same length). @throws std::invalid_argument if the lengths
/// differ or t_release <= t_step.
DropbackResult GibsonDropback(const std::vector<double>& t, const std::vector<double>& q,
                              double t_step, double t_release, double steady_tolerance);

/// A criterion's verdict: the first level (1-based) whose region holds the value, or
/// levels + 1 ("worse than N") when none does; 0 when the criterion could not be evaluated.
struct LevelVerdict {
  int level = 0;
  int defined = 0;     // how many levels the criterion's boundaries define
  std::string reason;  // why not evaluated (level 0)
  bool evaluated() const { return level > 0; }
  /// "1", "2", "3", "worse than 3" ("worse than 2" for a criterion with two levels), or
  /// "not evaluated".
  std::string Name() const;
};

/// CAP region of one level, Category A: cap_min <= CAP <= cap_max, zeta_min <= zeta <= zeta_max
/// (an absent bound is open).
struct CapRegion {
  std::optional<double> cap_min, cap_max, zeta_min, zeta_max;
  bool Contains(double cap, double zeta) const;
};
/// Equivalent time delay: tau_e <= max_s.
struct DelayRegion {
  double max_s = 0.0;
};
/// Bandwidth and phase delay: omega_BW >= the first point's omega and tau_p <= the piecewise
/// linear boundary through `tau_p_max` ([omega rad/s, tau_p s] pairs, omega ascending), held
/// constant beyond the last point.
struct BandwidthRegion {
  std::vector<std::pair<double, double>> tau_p_max;
  bool Contains(double omega_bw, double tau_p) const;
  double BoundAt(double omega_bw) const;  // -inf below the first point
};
/// Gibson: db_min <= DB / q_ss <= db_max (s) and q_peak / q_ss <= q_ratio_max.
struct DropbackRegion {
  double db_min_s = 0.0, db_max_s = 0.0, q_ratio_max = 0.0;
  bool Contains(double db_ratio_s, double q_ratio) const;
};

/// The criteria the map can report per cell (`map.criterion`).
enum class HqCriterion { kCap, kTauE, kBandwidth, kDropback };
const char* Name(HqCriterion c);
/// "cap", "tau_e", "bandwidth" or "dropback". @throws ConfigError naming `field`.
HqCriterion ParseHqCriterion(const std::string& name, const std::string& field);
/// Which run a criterion needs: the chirp (frequency domain) or else the pulse (dropback).
bool NeedsChirp(HqCriterion c);

/// A criterion's verdict and its value (CAP, tau_e s, omega_BW rad/s or DB/q_ss s; NaN when not
/// evaluated).
struct CriterionOutcome {
  HqCriterion criterion = HqCriterion::kCap;
  LevelVerdict verdict;
  double value = 0.0;
};
/// `{criterion, value, level, level_name, levels_defined, reason}`.
Json ToJson(const CriterionOutcome& o);

/// The level boundaries of the `hq_criteria` section (configs/paper.json, read by ReadHqParams in
/// evaluators/hq_criteria.h): the handbook's, Category A. Levels are tried in order.
struct HqLevels {
  std::vector<CapRegion> cap;
  std::vector<DelayRegion> tau_e;
  std::vector<BandwidthRegion> bandwidth;
  double bandwidth_gain_margin_db = 6.0, bandwidth_phase_margin_deg = 45.0;
  std::vector<DropbackRegion> dropback;
};

LevelVerdict CapLevel(const HqLevels& l, double cap, double zeta);
LevelVerdict DelayLevel(const HqLevels& l, double tau_e);
LevelVerdict BandwidthLevel(const HqLevels& l, double omega_bw, double tau_p);
LevelVerdict DropbackLevel(const HqLevels& l, double db_ratio_s, double q_ratio);

Json ToJson(const HqLevels& l);

Json ToJson(const BandwidthResult& b);
Json ToJson(const DropbackResult& d);
Json ToJson(const LevelVerdict& v);

}  // namespace adaptune
