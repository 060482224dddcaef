#pragma once
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"
#include "adaptune/src/transfer_function.h"

namespace adaptune {

/// One MUAD boundary curve (maximum unnoticeable added dynamics, Wood & Hodgkinson,
/// MIL-HDBK-1797; docs/model.md section 15): a rational function times a pure exponential,
///   B(s) = num(s)/den(s) e^(delay_exponent_s s),
/// read as a magnitude in dB (gain bounds) or a phase in degrees (phase bounds) at s = j omega.
struct MuadEnvelope {
  TransferFunction tf;
  double delay_exponent_s = 0.0;  // s; > 0 is a lead e^(+T s), < 0 a lag e^(-T s)
};

/// The four envelopes. Defaults are docs/model.md section 15; the sign of the upper phase bound's
/// exponential is disputed between sources, which is why it is a config value.
struct MuadParams {
  MuadEnvelope upper_gain{{{3.16, 31.61, 22.79}, {1.0, 27.14, 1.84}}, 0.0};
  MuadEnvelope lower_gain{{{0.0955, 9.92, 2.15}, {1.0, 11.6, 4.96}}, 0.0};
  MuadEnvelope upper_phase{{{68.89, 1100.12, -275.22}, {1.0, 39.94, 9.99}}, 0.0059};
  MuadEnvelope lower_phase{{{475.32, 184100.0, 29456.1}, {1.0, 11.66, 0.0389}}, -0.0072};
};

/// Reads `{upper_gain: {num, den, delay_exponent_s}, lower_gain: ..., upper_phase: ...,
/// lower_phase: ...}`; an absent curve keeps its default. Each curve must be proper, with a
/// non-zero leading denominator coefficient and no pole or zero on the imaginary axis (its phase
/// would be undefined there).
/// @throws ConfigError naming the field.
MuadParams ReadMuad(JsonReader r);
Json ToJson(const MuadParams& p);

/// |B(j omega)| in dB.
double GainDb(const MuadEnvelope& e, double omega);
/// arg B(j omega) in degrees, continuous in omega > 0: the sum of the factors' phases,
/// arg(c) + sum_zeros arg(j omega - z) - sum_poles arg(j omega - p), each factor taken on its
/// own continuous branch for omega > 0, plus (180/pi) delay_exponent_s omega; shifted by a
/// whole number of turns so that the omega -> 0+ limit lies in (-180, 180].
double PhaseDeg(const MuadEnvelope& e, double omega);

/// The four envelopes on a frequency grid.
struct MuadBounds {
  std::vector<double> omega;  // rad/s
  std::vector<double> upper_gain_db, lower_gain_db, upper_phase_deg, lower_phase_deg;
};
MuadBounds EvaluateMuad(const MuadParams& p, const std::vector<double>& omega);

/// A contiguous run of grid points where a deviation lies outside one envelope.
struct MuadExcursion {
  std::string bound;        // "upper_gain", "lower_gain", "upper_phase" or "lower_phase"
  double omega_from = 0.0;  // rad/s, first grid point outside
  double omega_to = 0.0;    // rad/s, last grid point outside
  int points = 0;
  double worst_omega = 0.0;    // rad/s, where the excess is largest
  double worst_excess = 0.0;   // dB or deg beyond the bound (positive)
  double min_coherence = 1.0;  // over the run's points
};

/// Every excursion of (deviation_db, deviation_deg) from the envelopes, scanning the grid in
/// order; grid points whose deviation is not finite (unresolved) end a run and are skipped.
/// `coherence` (same size, or empty) is only used to annotate the runs.
std::vector<MuadExcursion> FindExcursions(const MuadBounds& bounds,
                                          const std::vector<double>& deviation_db,
                                          const std::vector<double>& deviation_deg,
                                          const std::vector<double>& coherence);

Json ToJson(const MuadExcursion& e);

}  // namespace adaptune
