#pragma once
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// The two low-order equivalent systems (LOES) of MIL-HDBK-1797 (MIL-STD-1797A appendix A,
/// 4.2.1.2) for a pitch response to the command r (docs/model.md section 19):
///   pitch rate   q/r  = K (s + 1/T_theta2) e^(-tau_e s) / (s^2 + 2 zeta_sp omega_sp s +
///   omega_sp^2) load factor  nz/r = K e^(-tau_e s) / (s^2 + 2 zeta_sp omega_sp s + omega_sp^2)
/// K > 0: both responses of a nose-up command start with zero phase.
enum class LoesForm { kPitchRate, kLoadFactor };

const char* Name(LoesForm f);

struct LoesModel {
  LoesForm form = LoesForm::kPitchRate;
  double gain = 1.0;               // K (units of the response per unit of r, times 1/s for q/r)
  double omega_sp = 1.0;           // rad/s
  double zeta_sp = 0.7;            // -
  double one_over_T_theta2 = 1.0;  // 1/s; the pitch-rate form only (NaN for nz/r)
  double tau_e = 0.0;              // s, the equivalent time delay
  /// The model at s = j omega.
  std::complex<double> At(double omega) const;
};

/// The MIL-HDBK-1797 mismatch between a higher-order response H (the measured one) and a LOES
/// L at the same N frequencies,
///   M = (20 / N) sum_i [ (G_H - G_L)^2 + 0.01745 (phi_H - phi_L)^2 ],
/// gains in dB, phases in degrees (0.01745 = pi/180: 1 dB weighs as much as 7.57 deg). The phase
/// difference is arg(H / L) unwrapped along the grid, shifted by whole turns so that its mean
/// lies in (-180, 180]. Entries of H that are not finite are skipped (N counts the others).
/// @returns +inf when no entry is usable.
double LoesMismatch(const std::vector<double>& omega, const std::vector<std::complex<double>>& h,
                    const LoesModel& model);

/// Search settings of the fit (config section `hq_criteria.loes`, configs/README.md).
struct LoesFitOptions {
  double omega_min = 0.1;     // rad/s, the fitted range (MIL-HDBK-1797: 0.1 to 10 rad/s)
  double omega_max = 10.0;    // rad/s
  int min_points = 10;        // fewer usable points in the range: no fit (a status, not a throw)
  double good_fit_cost = 10;  // mismatch below which the fit is called good (reported only)
  // Bounds of the search (a fitted value on a bound is reported as such).
  double omega_sp_min = 0.1, omega_sp_max = 50.0;  // rad/s
  double zeta_min = 0.02, zeta_max = 5.0;          // -
  double zero_min = 0.01, zero_max = 50.0;         // 1/s, 1/T_theta2
  /// 1/T_theta2 held at this value instead of fitted (pitch-rate form), e.g. the airframe's.
  std::optional<double> fixed_one_over_T_theta2;
  /// Config key `one_over_T_theta2`: "fit" (false, the default: searched with the other
  /// parameters) or "airframe" (true: the caller holds 1/T_theta2 at the airframe's value
  /// through fixed_one_over_T_theta2, MIL-HDBK-1797's alternative for a pitch-rate fit alone).
  bool airframe_zero = false;
  double tau_min = 0.0, tau_max = 1.0;  // s
  int max_evaluations = 4000;           // per local search
  double xtol_rel = 1e-10;              // relative parameter tolerance of a local search
};

/// Reads `{omega_min, omega_max, min_points, good_fit_cost, one_over_T_theta2}` (all optional;
/// absent keys keep the defaults above). @throws ConfigError naming the field.
LoesFitOptions ReadLoesFitOptions(JsonReader r);
Json ToJson(const LoesFitOptions& o);

enum class LoesStatus {
  kOk,                // converged, inside the bounds
  kInsufficientData,  // fewer than min_points usable points in [omega_min, omega_max]
  kNotConverged,      // the best local search stopped on its evaluation budget
  kAtBound,           // converged on a bound of the search (the form may not suit the data)
};
const char* Name(LoesStatus s);

/// The outcome of a fit, in the spirit of Ceres' Solver::Summary.
struct LoesFit {
  LoesStatus status = LoesStatus::kInsufficientData;
  std::string message;
  LoesModel model;
  double cost = 0.0;  // the mismatch M at the fitted model (+inf without a fit)
  bool good = false;  // cost <= good_fit_cost
  int points = 0;     // usable points in the range
  int starts = 0;     // local searches run
  int evaluations = 0;
  bool zero_held = false;             // pitch-rate form: 1/T_theta2 was held (not searched)
  std::vector<std::string> at_bound;  // e.g. "tau_e lower"
  // On the usable points: the frequencies and the mismatch H / L (dB, deg).
  std::vector<double> omega, mismatch_db, mismatch_deg;
  bool ok() const { return status == LoesStatus::kOk || status == LoesStatus::kAtBound; }
  std::string Brief() const;
};

/// Fits the LOES of `form` to H(j omega) over [omega_min, omega_max] by minimising LoesMismatch:
/// K in closed form (the mean dB difference, which minimises the gain term for given dynamics),
/// the others by NLopt's Subplex (LN_SBPLX) on (ln omega_sp, ln zeta_sp, ln 1/T_theta2, tau_e)
/// from a fixed grid of starting points, the best polished once more. Deterministic.
/// Non-finite entries of H are skipped.
LoesFit FitLoes(const std::vector<double>& omega, const std::vector<std::complex<double>>& h,
                LoesForm form, const LoesFitOptions& options);

/// `{status, message, omega_sp_rad_s, zeta_sp, tau_e_s, one_over_T_theta2 (pitch rate only),
/// gain, fit_cost, good_fit, points, ...}`; values of a fit that did not run are null.
Json ToJson(const LoesFit& f);

}  // namespace adaptune
