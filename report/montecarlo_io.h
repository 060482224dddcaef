#pragma once
// The files of a Monte Carlo run (montecarlo, worstcase): samples.csv and summary.json, both
// computed from the rows alone, so that rows evaluated apart (shards) give the same files.
#include <cstdint>
#include <string>
#include <vector>

#include "adaptune/evaluators/monte_carlo.h"

namespace adaptune {

/// summary.json's format name and version.
inline constexpr const char* kMonteCarloFormat = "adaptune-montecarlo-1";

/// What a run was: the case, its map scenario and dispersion, the controllers, the seed, the
/// number of samples drawn (indices 0..samples-1) and where the resolved config was written.
struct MonteCarloRun {
  const CaseConfig& cfg;
  const MapParams& map;
  const MonteCarloParams& mc;
  std::vector<ControllerKind> controllers;
  std::uint64_t seed = 0;
  long samples = 0;
  std::string config_path;  // the resolved config the rerun commands read
};

/// The case's own value of each uncertain parameter (plant.pitch_break: map.pitch_break).
std::vector<double> NominalValues(const CaseConfig& cfg, const MapParams& map,
                                  const MonteCarloParams& mc);

/// `adaptune simulate --config <config_path> --controller <controller> --command <step>
/// --horizon <map horizon> --set ... --out <dir>`: the step of one point for one controller.
std::string SimulateCommand(const MonteCarloRun& run, const DispersedPoint& point,
                            const std::string& controller);
/// `adaptune montecarlo --config ... --seed S --samples N --only K --controllers ... --out
/// <dir>`: sample K again, through the same code.
std::string SampleCommand(const MonteCarloRun& run, std::uint64_t k);

/// One row per sample in the order of `rows` (sample-index order for a whole run): sample, the
/// drawn values, per controller `<name>.overshoot, .rise80_s, .settle5_s, .settle1_s, .level,
/// .status, .t_end_s` (and `.J` with the tuning command), every number exact (FormatNumber),
/// then the sample's status
/// (ok, inadmissible), the case's error for an inadmissible one, and its rerun command
/// (SimulateCommand with `<controller>`).
std::string SamplesCsv(const MonteCarloRun& run, const std::vector<DispersedResult>& rows);

/// The rows of a samples.csv that SamplesCsv wrote for the same run (the same parameters,
/// controllers and tuning command): every number is written exactly, so the rows come back bit
/// for bit, and SummaryJson of them is that of the run (what a merge of shards needs). The
/// outcome's J_diverged and a row's error of an admissible sample are not stored.
/// @throws ConfigError naming `field` and the line for a header or row that does not match.
std::vector<DispersedResult> ParseSamplesCsv(const MonteCarloRun& run, const std::string& text,
                                             const std::string& field);

/// Level counts, fractions and 95 % Clopper-Pearson intervals:
/// {"level_1": {"count", "fraction", "ci95": [lo, hi]}, ..., "level_3", "worse"}.
Json LevelsJson(const LevelStatistics& s);

/// The `n` worst admissible rows of controller c by `objective` (largest first, ties by index),
/// each with its value, level, status, parameter values and rerun commands.
Json WorstSamples(const MonteCarloRun& run, const std::vector<DispersedResult>& rows, size_t c,
                  Objective objective, int n);

/// summary.json (format kMonteCarloFormat): the run, per controller the levels, samples,
/// diverged count, rank correlations with the overshoot and the worst samples by overshoot and
/// settle1 (and J), the inadmissible samples, and the provenance (version, resolved config).
Json SummaryJson(const MonteCarloRun& run, const std::vector<DispersedResult>& rows);

}  // namespace adaptune
