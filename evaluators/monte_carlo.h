#pragma once
// Dispersed robustness (docs/model.md section 20): every uncertain parameter of the case drawn at
// once from its distribution, each sample flown on the robust-performance map's step (and
// optionally the tuning command), levels counted with exact confidence intervals.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/evaluators/robust_map.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/config.h"

namespace adaptune {

enum class Distribution { kNormal, kUniform, kLogUniform, kBernoulli };
const char* Name(Distribution d);

/// One uncertain parameter of `montecarlo.parameters` (configs/README.md):
///   {"path": "plant.Ma", "distribution": "normal", "mean": -0.484, "sigma": 0.2,
///    "truncation": [-1.0, 0.5]}
///   {"path": "plant.Me", "distribution": "uniform", "min": -92.9, "max": -61.9}
///   {"path": "plant.lambda", "distribution": "loguniform", "min": 0.5, "max": 2.0}
///   {"path": "plant.pitch_break", "distribution": "bernoulli", "p": 0.5}
/// The path is one of UncertainPaths(). The value of a sample is the inverse CDF of its
/// distribution at one uniform draw u in (0, 1) (a truncated normal: u mapped into
/// [Phi(a), Phi(b)] first; bernoulli: 1 (true) when u < p).
struct UncertainParameter {
  std::string path;
  Distribution distribution = Distribution::kUniform;
  double mean = 0.0, sigma = 0.0;  // normal
  double min = 0.0, max = 0.0;     // uniform, loguniform; the truncation of a normal
  bool truncated = false;          // normal only: [min, max] is its truncation
  double p = 0.5;                  // bernoulli: probability of 1 (true)
  /// The value at uniform draw u in (0, 1).
  double Quantile(double u) const;
  /// The box the worst-case search covers: [min, max] for uniform, loguniform and a truncated
  /// normal, mean ± box_sigmas sigma for an untruncated one, [0, 1] for bernoulli.
  std::pair<double, double> Box(double box_sigmas) const;
  /// The value for the search's unit coordinate s in [0, 1] over Box(): linear, logarithmic for
  /// loguniform, 0 below 1/2 and 1 from 1/2 for bernoulli.
  double FromUnit(double s, double box_sigmas) const;
  /// "normal(mean -0.484, sigma 0.2) truncated to [-1, 0.5]" and so on.
  std::string Describe() const;
};

/// The config paths a parameter may disperse: the truth aircraft (plant.Za, plant.Zq, plant.Ma,
/// plant.Mq, plant.Ze, plant.Me, plant.lambda, plant.alpha_break_deg, plant.pitch_break_Ma0,
/// plant.eta_bias, plant.pitch_break), the unmodelled delay input.tau, and the actuator's
/// coefficients input.actuator.num[i] / input.actuator.den[i] (i an index of that array in the
/// case). plant.V and plant.g are not: they set the reference model too.
std::vector<std::string> UncertainPaths(const CaseConfig& cfg);

/// The `montecarlo` section (configs/README.md). `samples` and `seed` are the defaults of the
/// CLI's --samples and --seed.
struct MonteCarloParams {
  std::vector<UncertainParameter> parameters;
  long samples = 1000;
  std::uint64_t seed = 1;
  bool tuning_command = false;  // also fly the case's tuning command and report its cost J
  /// Default: map.controllers.
  std::vector<ControllerKind> controllers;
  double box_sigmas = 3.0;  // the worst-case box of an untruncated normal
  int worst_samples = 10;   // samples listed per controller and objective in summary.json
  long max_samples = 10'000'000;
  Json worst_case = Json::object();  // `montecarlo.worst_case`, read by tuner/worst_case.h
};

/// Reads and validates `cfg.montecarlo` and the map section it flies (path "montecarlo"):
/// distributions with their parameters (sigma > 0, min < max, loguniform min > 0, p in [0, 1],
/// a normal's mean inside its truncation), known paths, no path twice, and every finite end of
/// every support admissible for the case (set alone into the config, as ParseConfig reads it).
/// @throws ConfigError naming the field, e.g. `montecarlo.parameters[2].distribution`.
MonteCarloParams ReadMonteCarloParams(const CaseConfig& cfg);
Json ToJson(const MonteCarloParams& p);

/// Sample k's uniform draw for parameter j: a pure function of (seed, k, j), through SplitMix64
/// (Steele, Lea and Flood 2014): u = (top 52 bits of Mix(Mix(Mix(seed) ^ k) ^ j) + 1/2) 2^-52,
/// in [2^-53, 1 - 2^-53] (so a normal draw is within 8.2 sigma of its mean). No engine state and no
/// standard-library distribution: a sample is the same for any thread count, shard or standard
/// library.
double SampleUniform(std::uint64_t seed, std::uint64_t k, std::uint64_t j);
/// The uniform in (0, 1) of 64 random bits x: ((x >> 12) + 1/2) 2^-52, from 2^-53 (x = 0) to
/// 1 - 2^-53 (x = 2^64 - 1), both exact: never 0 or 1, so every quantile is finite.
double UnitFromBits(std::uint64_t x);
/// SplitMix64's output function.
std::uint64_t SplitMix64(std::uint64_t x);

/// The parameter values of one sample (one per parameter, in config order).
std::vector<double> DrawSample(const MonteCarloParams& mc, std::uint64_t seed, std::uint64_t k);

/// A point of the uncertainty space made concrete: the case with the values set, and how to
/// re-run its step alone (`adaptune simulate --config <resolved config> --controller K
/// --command <command> --horizon <horizon> --set <overrides>...`).
struct DispersedPoint {
  std::vector<double> values;
  std::vector<std::string> overrides;  // plant.pitch_break first (the map's, unless dispersed)
  std::string command;                 // the step, `--command` form
  std::string error;                   // non-empty: the case refused these values (ConfigError)
};

/// What one controller does on one point.
struct DispersedOutcome {
  CellOutcome step;         // the map's step: metrics and level
  std::optional<double> J;  // with tuning_command: the tracking cost of the tuning command
  bool J_diverged = false;
};

/// One evaluated sample (or search point): the point and one outcome per controller; an
/// inadmissible point (error set) has no outcomes.
struct DispersedResult {
  std::uint64_t index = 0;  // the sample index (a search point: its evaluation number)
  DispersedPoint point;
  std::vector<DispersedOutcome> outcomes;  // [controller]
  bool ok() const { return point.error.empty(); }
};

/// The case of a point: the resolved config with plant.pitch_break set to map.pitch_break for
/// the step (as in every map cell) unless it is dispersed, then every value set.
DispersedPoint MakePoint(const CaseConfig& cfg, const MapParams& map, const MonteCarloParams& mc,
                         const std::vector<double>& values);

/// Runs every controller of `controllers` on `values`: the map's step on the point's case (truth
/// plant and input.tau from it, the controllers' design and gains untouched) and, with
/// mc.tuning_command, the tuning command on the same case but with the case's own
/// plant.pitch_break unless it is dispersed. Serial and deterministic: a pure function of its
/// arguments.
DispersedResult EvaluatePoint(const CaseConfig& cfg, const MapParams& map,
                              const MonteCarloParams& mc,
                              const std::vector<ControllerKind>& controllers,
                              const std::vector<double>& values, std::uint64_t index = 0);

/// EvaluatePoint(cfg, map, mc, controllers, values[i], indices[i]) of every point, the same
/// results bit for bit, each controller's step runs of the points side by side in the batched
/// kernel's lanes (EvaluateSteps). Serial; EvaluateSamples and EvaluatePoints run it on chunks
/// of BestBatchWidth() points.
std::vector<DispersedResult> EvaluatePointBatch(const CaseConfig& cfg, const MapParams& map,
                                                const MonteCarloParams& mc,
                                                const std::vector<ControllerKind>& controllers,
                                                const std::vector<std::vector<double>>& values,
                                                const std::vector<std::uint64_t>& indices);

using MonteCarloProgress = std::function<void(size_t done, size_t total)>;

struct MonteCarloOptions {
  int threads = 0;              // 0: oneTBB's default, 1: serial, N: an arena of N threads
  MonteCarloProgress progress;  // thread-safe, as MapProgress
};

/// Evaluates the samples `indices` (any list, in any order; a shard is a sub-range): result i is
/// sample indices[i], DrawSample(mc, seed, indices[i]) evaluated by EvaluatePoint (in chunks of
/// BestBatchWidth() samples, each chunk's runs in the batched kernel's lanes: EvaluatePointBatch).
/// Each chunk writes only its own slots, so the result does not depend on the thread count.
std::vector<DispersedResult> EvaluateSamples(const CaseConfig& cfg, const MapParams& map,
                                             const MonteCarloParams& mc,
                                             const std::vector<ControllerKind>& controllers,
                                             std::uint64_t seed,
                                             const std::vector<std::uint64_t>& indices,
                                             const MonteCarloOptions& options = {});

/// Evaluates arbitrary points (the worst-case study's grid) in parallel, as EvaluateSamples.
std::vector<DispersedResult> EvaluatePoints(const CaseConfig& cfg, const MapParams& map,
                                            const MonteCarloParams& mc,
                                            const std::vector<ControllerKind>& controllers,
                                            const std::vector<std::vector<double>>& points,
                                            const MonteCarloOptions& options = {});

/// The objectives a worst case maximises, and their value on one outcome: overshoot (fraction),
/// settle1 (s; never settled: 2 x map.after_step), J (needs the tuning command). A diverged run is
/// worse than any finite one: 1e6 (2 - t_end / horizon), larger the earlier it diverged.
enum class Objective { kOvershoot, kSettle1, kJ };
const char* Name(Objective o);
/// @throws ConfigError naming `field`.
Objective ParseObjective(const std::string& name, const std::string& field);
double ObjectiveValue(Objective o, const DispersedOutcome& out, const MapParams& map);

/// Level statistics of one controller over the admissible samples of a set of rows.
struct LevelStatistics {
  std::array<size_t, 4> counts{};  // level 1, 2, 3, worse than 3
  size_t samples = 0;              // admissible samples (the counts sum to it)
  size_t diverged = 0;
  /// Clopper-Pearson 95 % interval of level l's fraction (l = 0..3).
  std::pair<double, double> Interval(int l, double confidence = 0.95) const;
  double Fraction(int l) const;
};
LevelStatistics CountLevels(const std::vector<DispersedResult>& rows, size_t controller);

/// Spearman's rank correlation of each parameter with controller c's overshoot over the
/// admissible rows (a diverged run ranks above every finite overshoot).
std::vector<double> OvershootRankCorrelations(const std::vector<DispersedResult>& rows,
                                              size_t controller);

}  // namespace adaptune
