#pragma once
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/src/config.h"
#include "adaptune/tuner/ga.h"
#include "adaptune/tuner/tuning_problem.h"

namespace adaptune::tuner {

enum class Algorithm { kGa, kIsres, kGaCobyla };
/// @throws ConfigError naming `field` unless `name` is ga, isres or ga+cobyla.
Algorithm ParseAlgorithm(const std::string& name, const std::string& field);
const char* Name(Algorithm a);

/// The whole `tuner` section of the config (configs/README.md documents every key).
struct TunerOptions {
  Algorithm algorithm = Algorithm::kGa;
  GaOptions ga;
  bool initial_from_config = true;    // the config's gains are individual 0 of the first population
  long polish_evaluations = 200;      // ga+cobyla: COBYLA's share of max_evaluations
  double cobyla_initial_step = 0.05;  // fraction of each gene's range
  double cobyla_xtol = 1e-3;          // gene units (decades for log genes)
  double screen_scan_step = 0.05;     // s, the margin check's scan step during the search
  double verification_grid = 0.002;   // s, the grid the reported best must be stable on
  /// The genes of every tunable registered controller, by registry index: the config's
  /// `tuner.genes.<name>` where given, else the controller's DefaultGenes.
  std::vector<std::vector<GeneSpec>> genes_by_id;
  const std::vector<GeneSpec>& genes(ControllerKind k) const { return genes_by_id.at(k.id()); }
};

/// Reads and validates `tuner` strictly (every key required, unknown keys rejected).
/// @throws ConfigError naming `tuner.<field>`.
TunerOptions ReadTunerOptions(const Json& tuner);
/// The rules between `o` and the rest of the case (the margin check's scan step within the
/// tdm limits, the verification grid within it), which Tuning's constructor checks too.
/// @throws ConfigError naming `tuner.<field>`.
void CheckTunerOptions(const CaseConfig& cfg, const TunerOptions& o);

/// What a tuning run ends with. For ga+cobyla `log` holds the GA's generations followed by
/// the polish's blocks; `ga` is the GA's final state (what the checkpoint stores).
struct TuneOutcome {
  Individual best;
  long evaluations = 0;
  int generations = 0;  // GA generations after the initial population (ISRES: blocks)
  std::string stop_reason;
  std::vector<GenerationLog> log;
  std::optional<GaState> ga;
};

/// The reported best's check on a fine delay grid (docs/model.md section 12, version 2): the
/// search screens individuals on a coarse scan; afterwards the candidates of the final
/// population that the screen found feasible are verified in rank order, stable at every
/// delay k * grid over [0, required], and the first that passes is reported.
struct Verification {
  double grid_s = 0.0;
  int runs = 0;                // simulations over all candidates tried
  bool passed = false;         // the reported best passed
  int candidates_tried = 0;    // 1 when the screen's best passed
  int screening_failures = 0;  // candidates the screen passed and the grid did not
  std::vector<Json> failed;    // per failed candidate: rank, J, first unstable delay
};

/// Measurements made once after the search (not counted in `evaluations`): the verification
/// that picks the reported best, its full time-delay margin search and HQ delay margins, and
/// the config's own gains scored for comparison.
struct TuneSummary {
  Individual best;  // the reported best: the first candidate that passed verification
  Verification verification;
  TdmResult margin;
  HqDelayMargin hq;
  std::vector<std::string> at_bound;  // "G_eI lower", ...
  Individual config_gains;
};

/// Thrown by a Tuning::Progress callback to end the run after the generation (or NLopt block)
/// it was called for: Run then returns that point's outcome, as if a stopping rule had held,
/// with stop_reason "stopped by the caller" (the Python bindings' callback uses it). The
/// callback is not called again for that run.
struct StopTuning {};
inline constexpr const char* kStoppedByCaller = "stopped by the caller";

/// One tuning job: the problem, the options and the batch evaluator. Construct (validates
/// everything, computes the desired response), then Run.
class Tuning {
 public:
  /// Called after each generation (GA) or block of `population` evaluations (NLopt) with the
  /// whole log so far and, for GA generations, the state to checkpoint.
  using Progress = std::function<void(const std::vector<GenerationLog>& log, const GaState* state)>;

  /// @param threads for the batch evaluator: 1 serial, N > 1 an arena of N, 0 oneTBB's default.
  /// @throws ConfigError for an invalid `tuner` section or option combination.
  /// @param remote when given, the search's batches are evaluated there (MPI ranks).
  Tuning(const CaseConfig& cfg, ControllerKind kind, int threads = 1, RemoteBatch remote = {});

  const TuningProblem& problem() const { return problem_; }
  const TunerOptions& options() const { return options_; }
  /// The GA's options with the evaluation budget left to it (ga+cobyla keeps the polish's).
  const GaOptions& ga_options() const { return ga_.options(); }
  /// Generations (or NLopt blocks) the run plans at most, for progress estimates.
  int PlannedGenerations() const;
  /// Evaluations the run plans at most (the GA's if it runs to max_generations).
  long PlannedEvaluations() const;

  /// Runs the algorithm; `resume` continues a GA state (from a checkpoint). `progress` may end
  /// the run early by throwing StopTuning.
  TuneOutcome Run(std::optional<GaState> resume = std::nullopt,
                  const Progress& progress = {}) const;
  /// Verification, the full margins of the reported best and the config's gains' score.
  TuneSummary Summarise(const TuneOutcome& out) const;

  /// result.json without provenance (the CLI adds it) and without timing.
  Json Result(const TuneOutcome& out, const TuneSummary& summary) const;
  /// history.csv: one row per generation.
  std::string HistoryCsv(const std::vector<GenerationLog>& log) const;
  /// tuned.json: the resolved config with the best gains written in.
  Json TunedConfig(const Individual& best) const;
  /// checkpoint.json without timing and checksum (the CLI adds timing, then SealCheckpoint):
  /// format, controller, algorithm, config, state.
  Json Checkpoint(const GaState& state) const;

  /// The values of an individual's tuned gains by name.
  Json Parameters(const Genes& x) const;

 private:
  CaseConfig cfg_;
  ControllerKind kind_;
  TunerOptions options_;
  TuningProblem problem_;
  Ga ga_;
  BatchEvaluator eval_;
};

}  // namespace adaptune::tuner
