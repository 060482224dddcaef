#pragma once
#include <complex>
#include <limits>
#include <string>
#include <vector>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"
#include "adaptune/src/transfer_function.h"

namespace adaptune {

/// The frequency grid and refinement of the margin search. Crossovers are first bracketed on a
/// log-spaced grid and then refined by bisection on log omega to `log_tolerance`.
struct MarginOptions {
  double omega_min = 1e-4;       // rad/s, low end of the grid
  double omega_max = 1e4;        // rad/s, high end of the grid
  int points_per_decade = 2000;  // grid density
  double log_tolerance = 1e-13;  // width of a refined bracket in ln(omega)
  /// @throws std::invalid_argument naming the field that is out of range.
  void Validate() const;
};

/// One gain crossover |L(j omega)| = 1.
struct GainCrossover {
  double omega = 0.0;             // rad/s
  double phase_deg = 0.0;         // arg L(j omega), deg in (-180, 180]
  double phase_margin_deg = 0.0;  // 180 + phase_deg, wrapped to (-180, 180]
  /// The pure delay that brings this crossover onto -1: the extra phase lag needed,
  /// phase_margin_deg taken in [0, 360), divided by omega.
  double delay_margin_s = 0.0;
};

/// One phase crossover arg L(j omega) = -180 deg (mod 360).
struct PhaseCrossover {
  double omega = 0.0;           // rad/s
  double magnitude = 0.0;       // |L(j omega)|
  double gain_margin_db = 0.0;  // -20 log10 |L(j omega)|
};

/// Classical margins of an LTI loop gain L(s) (closed loop 1 + L = 0, i.e. negative feedback).
/// The time-delay margin is the minimum over every gain crossover of PM / omega_c (PM taken in
/// [0, 360) deg), 0 if the closed loop is unstable without delay, +inf if there is no gain
/// crossover. The reported phase margin is the smallest over the crossovers (as Matlab's and
/// Octave's `margin` report it); the reported gain margin is the one of smallest |dB|.
struct LoopMargins {
  bool closed_loop_stable = false;
  std::vector<std::complex<double>> closed_loop_poles;
  std::vector<GainCrossover> gain_crossovers;    // ascending omega
  std::vector<PhaseCrossover> phase_crossovers;  // ascending omega
  double time_delay_margin_s = std::numeric_limits<double>::infinity();
  double delay_crossover_rad_s = std::numeric_limits<double>::quiet_NaN();  // sets the TDM
  double phase_margin_deg = std::numeric_limits<double>::infinity();
  double crossover_rad_s = std::numeric_limits<double>::quiet_NaN();  // of phase_margin_deg
  double gain_margin_db = std::numeric_limits<double>::infinity();
  double phase_crossover_rad_s = std::numeric_limits<double>::quiet_NaN();
  /// The stability (vector) margin min |1 + L(j omega)| over the grid, refined by golden-section
  /// search on ln(omega) to log_tolerance: the distance of the Nyquist curve from -1 (the `sm`
  /// of python-control's stability_margins), and the frequency where it occurs.
  double stability_margin = std::numeric_limits<double>::infinity();
  double stability_margin_rad_s = std::numeric_limits<double>::quiet_NaN();
  int grid_points = 0;
  std::vector<std::string> warnings;  // e.g. |L| > 1 at the top of the grid
  std::string Brief() const;
};

/// Margins of the SISO loop gain `loop` (closed loop: u = -L u).
/// @throws std::invalid_argument if `loop` is not SISO or the options are invalid.
LoopMargins ComputeMargins(const StateSpace& loop, const MarginOptions& options = {});

/// The LTI loop of the baseline controller (eq. 32) broken at u_cmd, as the loop gain L(s) with
/// the closed loop 1 + L = 0: u_cmd -> modelled input channel (filter, Pade, actuator, no pure
/// delay) -> plant without pitch break -> y* = [nz, q, eI] -> -u_BL. `kDesired` uses
/// DesiredPlant (design coefficients, lambda = 1); `kBaseline` the case's true plant (its
/// coefficients and lambda) with the pitch break removed.
/// @throws ConfigError naming `field` for mrac or l1 (adaptive loops are not LTI).
StateSpace BrokenLoop(const CaseConfig& cfg, ControllerKind kind,
                      const std::string& field = "--controller");

/// ComputeMargins(BrokenLoop(cfg, kind)).
LoopMargins AnalyticMargins(const CaseConfig& cfg, ControllerKind kind,
                            const MarginOptions& options = {});

/// Frequency response of `loop` on a log grid: omega, |L| in dB, unwrapped phase in deg.
struct FrequencyResponse {
  std::vector<double> omega, magnitude_db, phase_deg;
};
FrequencyResponse LoopFrequencyResponse(const StateSpace& loop, double omega_min, double omega_max,
                                        int points_per_decade);

/// Margins as JSON: infinite values become null, every crossover is listed.
Json ToJson(const LoopMargins& m);

}  // namespace adaptune
