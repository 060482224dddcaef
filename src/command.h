#pragma once
#include <string>
#include <utility>
#include <vector>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// Exponential sweep for frequency-response identification (docs/model.md section 15):
///   omega(t) = omega_min exp(c t'),  c = ln(omega_max/omega_min)/duration,  t' = t - start,
///   r(t) = amplitude w(t') sin(omega_min (exp(c t') - 1) / c),
/// with w a raised-cosine fade-in and fade-out of `fade` seconds.
struct ChirpParams {
  double omega_min = 0.1;   // rad/s
  double omega_max = 10.0;  // rad/s
  double amplitude = 2.0;   // g
  double duration = 90.0;   // s
  double fade = 5.0;        // s
  double start = 1.0;       // s
  double Value(double t) const;
  double Frequency(double t) const;  // instantaneous rad/s
};

ChirpParams ReadChirp(JsonReader r);
Json ToJson(const ChirpParams& c);

/// A load-factor command r(t) in g. Commands are piecewise constant over an integration step:
/// the value held through step n (all four RK4 stages) is the command at t_n = n dt, and a step
/// switch at t_s takes effect at step n = round(t_s / dt).
struct CommandSpec {
  enum class Kind { kSteps, kTable, kChirp };
  Kind kind = Kind::kSteps;
  double initial = 0.0;                             // g, before the first switch
  std::vector<std::pair<double, double>> switches;  // (t_s in s, value in g), ascending t
  std::vector<double> table_t, table_r;             // kTable: linear interpolation, held at ends
  ChirpParams chirp;                                // kChirp

  /// r_n for n = 0..steps (steps + 1 values).
  std::vector<double> Sample(double dt, int steps) const;
  /// The step amplitude and time of the first switch (for step metrics).
  double FirstStepTime() const;
  double FirstStepValue() const;
  std::string Describe() const;
};

/// Reads the config's `command` object: `{"initial": 0, "steps": [[1, 1], [11, 0]]}`.
CommandSpec ReadCommand(JsonReader r);
Json ToJson(const CommandSpec& c);

/// Parses the CLI form: `steps:1=1,11=0` (1 g from t = 1 s, 0 from 11 s), `chirp` (the
/// config's chirp), or the path of a CSV file with columns `t,r` (header optional).
/// @throws ConfigError naming `--command`.
CommandSpec ParseCommandArgument(const std::string& arg, const ChirpParams& chirp);

/// A single step of `amplitude` at `t0`.
CommandSpec StepCommand(double t0, double amplitude);

}  // namespace adaptune
