#pragma once
// Multi-objective tuning (the `pareto` subcommand): the genes and bounds of `tune`, objectives
// the tuning cost J (minimised), the version-2 time-delay margin (maximised, the full search
// of docs/model.md section 12 capped at pareto.max_margin_s) and optionally the level-2 HQ
// delay margin (maximised, capped likewise), searched by NSGA-II (tuner/nsga2.h).
#include <optional>
#include <string>
#include <vector>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/src/config.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/nsga2.h"
#include "adaptune/tuner/tuning_problem.h"

namespace adaptune::tuner {

enum class ObjectiveKind { kJ, kTimeDelayMargin, kHqDelayMargin };
/// "J", "time_delay_margin", "hq_delay_margin".
const char* Name(ObjectiveKind k);
/// The objective's column in front.csv and key of the reference point: "J",
/// "time_delay_margin_s", "hq_delay_margin_s".
const char* Column(ObjectiveKind k);

/// The `pareto` section of the config (configs/README.md documents every key): every key
/// required, unknown keys refused.
struct ParetoOptions {
  Nsga2Options nsga;
  std::vector<ObjectiveKind> objectives;  // J, time_delay_margin[, hq_delay_margin]
  double max_margin_s = 1.0;
  /// s, the scan step of the margin searches during the search; the final population is
  /// verified with the full search's tdm.scan_step (equal to it: no verification needed).
  double screen_scan_step = 0.05;
  bool initial_from_config = true;
  /// The hypervolume's reference point in natural units, by objective (J, margins in s): a
  /// point counts only if it is better in every objective (J below, margins above).
  std::vector<double> reference_point;
  std::vector<double> read_margins_s;  // margins at which the best J is read off each front
  bool has(ObjectiveKind k) const;
};

/// @param cfg the case (its `pareto` section, and `tdm` for the bounds of max_margin_s).
/// @throws ConfigError naming `pareto.<field>` (e.g. pareto.objectives[1], pareto.population,
/// pareto.reference_point.J), or `pareto` when the section is missing.
ParetoOptions ReadParetoOptions(const CaseConfig& cfg);
Json ToJson(const ParetoOptions& o);

/// Which scan a ParetoProblem's margin searches use: the search's screen
/// (pareto.screen_scan_step) or the full search's tdm.scan_step (the verification).
enum class MarginScan { kScreen, kFull };

/// The problem for one controller. Objectives (minimised): J, -margin, [-hq margin]. The margin
/// is TimeDelayMargin on a copy of the case with tdm.max_delay = max_margin_s (scan in
/// pareto.screen_scan_step or tdm.scan_step, by `scan`; bisection to tdm.resolution; every
/// scanned delay up to the cap stable gives the cap); the HQ margin is HqDelayMargins' level 2 with
/// the same cap, -tdm.hq_grid when level 2 is not reached even without delay. The cost run and the
/// margin searches run as parallel tasks. Thread-safe. Extras, in order: linf, rms, control,
/// diverged, margin_at_cap (0/1), margin_runs, hq_runs.
class ParetoProblem final : public MultiObjectiveProblem {
 public:
  /// @throws ConfigError as TuningProblem (no gene tuned, controller not tunable).
  ParetoProblem(const CaseConfig& cfg, ControllerKind kind, std::vector<GeneSpec> genes,
                const ParetoOptions& options, MarginScan scan = MarginScan::kScreen);
  Value Evaluate(const Genes& genes) const override;
  /// Evaluate of every point, the same values bit for bit: in groups of BatchGroupSize()
  /// points, the cost runs and the margin searches share the batched kernel's lanes (Costs,
  /// TimeDelayMargins); the HQ delay margins run point by point, as tasks.
  std::vector<Value> EvaluateBatch(const std::vector<Genes>& points) const override;
  bool HasEvaluateBatch() const override { return true; }
  tuner::Bounds Bounds() const override { return tuning_.Bounds(); }
  std::string Name() const override;
  std::vector<std::string> GeneNames() const override { return tuning_.GeneNames(); }
  std::vector<std::string> ObjectiveNames() const override;
  std::vector<std::string> ExtraNames() const override;
  const TuningProblem& tuning() const { return tuning_; }
  const std::vector<ObjectiveKind>& objectives() const { return objectives_; }
  /// Natural value (J, margin in s) of objective i of a minimised vector.
  double Natural(const std::vector<double>& f, size_t i) const;
  /// s, the scan step of this problem's margin searches.
  double scan_step() const { return base_.tdm.scan_step; }
  enum Extra { kLinf, kRms, kControl, kDiverged, kMarginAtCap, kMarginRuns, kHqRuns, kNumExtras };

 private:
  bool HasHq() const;
  Value Assemble(const CostTerms& cost, const TdmResult& margin, const HqDelayMargin& hqm) const;

  TuningProblem tuning_;
  CaseConfig base_;  // the case the runs use (Stripped: tdm.max_delay at the cap)
  std::vector<ObjectiveKind> objectives_;
  double max_margin_s_;
};

/// The point of a front with the smallest J among those with margin >= `margin_s` (within
/// 1e-9 s); nullopt if none.
std::optional<size_t> BestJAtMargin(const std::vector<double>& J, const std::vector<double>& margin,
                                    double margin_s);

/// The checkpoint of a `pareto` run: the resolved config, the controllers in run order and the
/// NSGA-II state of each that has started. Sealed with tune's checksum (CheckpointChecksum).
/// Format 2 added `version` and `git_commit`, the writer's; format 1 is refused (it does not say
/// which program wrote it).
inline constexpr const char* kParetoCheckpointFormat = "adaptune-pareto-checkpoint-2";
struct ParetoCheckpoint {
  Json config;
  std::vector<ControllerKind> controllers;
  std::vector<std::optional<Nsga2State>> states;  // by position in `controllers`
  double elapsed_s = 0.0;
  CheckpointWriter writer;  // read: the file's; ToJson writes this program's
};
/// Without timing and checksum: format, this program's version and git_commit, config,
/// controllers, states (null: not started).
Json ToJson(const ParetoCheckpoint& cp);
/// Refuses anything but an undamaged checkpoint of this format: valid JSON, the format tag, the
/// checksum, the writer's version (ReadWriter), then every field: the config parses with a valid
/// pareto section, the controllers are tunable and distinct, each state is well-formed and fits its
/// controller's problem (CheckState; each controller's run is independent of the others', so after
/// a raised max_generations each continues from its own state), timing finite. `max_generations`
/// (>= 0) replaces pareto.max_generations of the stored config (what
/// --max-generations changes on resume). `file` names the file in messages.
/// @throws ConfigError (path: the field, message "<file>: ...") and nothing else.
ParetoCheckpoint ReadParetoCheckpoint(const std::string& text, const std::string& file,
                                      std::optional<int> max_generations);

}  // namespace adaptune::tuner
