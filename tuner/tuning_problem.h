#pragma once
#include <string>
#include <vector>

#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/closed_loop.h"
#include "adaptune/src/config.h"
#include "adaptune/tuner/problem.h"

namespace adaptune::tuner {

/// One tunable gain (config `tuner.genes.<controller>[i]`): which config field it sets, its
/// bounds in physical units, and whether the GA searches it on a log10 or a linear scale.
/// A gene with `tune = false` keeps the config's value.
struct GeneSpec {
  std::string name;  // e.g. "G_nz"
  std::string path;  // e.g. "mrac.gamma[0]"; one of TunablePaths(kind)
  double lower = 0.0, upper = 0.0;
  bool log = true;
  bool tune = true;
};

/// The config fields a gene of `kind` may set: what the controller declares (Genes(), e.g.
/// mrac.gamma[0..2], mrac.gamma_lambda for MRAC; the same under l1. plus l1.k for L1).
std::vector<std::string> TunablePaths(ControllerKind kind);
/// The controller's own tunable gains with their default bounds and scales, all tuned: what
/// `tuner.genes.<controller>` defaults to when the config does not list them.
std::vector<GeneSpec> DefaultGenes(ControllerKind kind);

/// Reads and validates `tuner.genes.<controller>` (path `prefix`).
/// @throws ConfigError naming the element and field.
std::vector<GeneSpec> ReadGenes(const Json& j, ControllerKind kind, const std::string& prefix);
Json ToJson(const GeneSpec& g);

/// The value of `path` (one of TunablePaths) in the parsed case.
double GetGain(const CaseConfig& cfg, const std::string& path);
/// Sets the struct field behind `path`; the case's JSON image is not touched.
void SetGain(CaseConfig* cfg, const std::string& path, double value);

/// The tuning problem of the paper's Section 4 (docs/model.md sections 11-13):
///   minimise J(genes) = TuningCost of the controller with the genes' gains
///   subject to   time-delay margin >= tdm.required,
/// violation = max(0, tdm.required - margin), the margin found by CheckDelayMargin (its
/// bisection grades how far below the requirement an individual is). The desired response is
/// computed once, here; Fitness copies a stripped CaseConfig, sets the gains in its struct
/// fields and runs ~8 simulations. Thread-safe: no mutable state.
/// Extras, in order: linf, rms, control (the weighted J terms), margin_s (a lower bound equal
/// to tdm.required when satisfied), diverged (0/1, the tuning run), margin_runs.
class TuningProblem final : public Problem {
 public:
  /// @param screen_scan_step the scan step (s) of the margin check during the search; 0: the
  /// case's tdm.scan_step. The reported best is verified on a finer grid afterwards (Tuning).
  /// @throws ConfigError if no gene is tuned or kind is not adaptive.
  TuningProblem(const CaseConfig& cfg, ControllerKind kind, std::vector<GeneSpec> genes,
                double screen_scan_step = 0.0);

  FitnessValue Fitness(const Genes& genes) const override;
  /// Fitness of every point, the same values bit for bit: in groups of BatchGroupSize() points
  /// (ForEachGroup), the individuals' cost runs and margin checks share the batched kernel's
  /// lanes (Costs, CheckDelayMargins), in oneTBB tasks.
  std::vector<FitnessValue> BatchFitness(const std::vector<Genes>& points) const override;
  bool HasBatchFitness() const override { return true; }
  /// TuningCost(cases[i], kind(), desired()) of every case (gains set by Apply or ApplyTo), the
  /// same bits, the runs as lanes of the batched kernel in oneTBB tasks (SimulateInTasks).
  /// @throws std::invalid_argument if a case has another sim.dt or sim.divergence_nz.
  std::vector<CostTerms> Costs(const std::vector<CaseConfig>& cases) const;
  tuner::Bounds Bounds() const override;
  std::string Name() const override;
  std::vector<std::string> GeneNames() const override;
  std::vector<std::string> ExtraNames() const override;

  /// Physical values of the tuned genes (10^g for log genes).
  std::vector<double> Decode(const Genes& genes) const;
  /// Gene-space image of the case's current values of the tuned gains.
  Genes ConfigGenes() const;
  /// The case with the genes' gains set (struct fields only; its JSON members are empty).
  CaseConfig Apply(const Genes& genes) const;
  /// Sets the genes' gains in `cfg`'s struct fields (a full case keeps its JSON sections).
  void ApplyTo(CaseConfig* cfg, const Genes& genes) const;
  /// The resolved config JSON of `cfg` with the genes' gains written at their paths: a full
  /// config that every subcommand accepts via --config.
  Json TunedConfig(const Json& resolved, const Genes& genes) const;

  ControllerKind kind() const { return kind_; }
  const std::vector<GeneSpec>& tuned() const { return tuned_; }
  const DesiredResponse& desired() const { return desired_; }
  const CaseConfig& base() const { return base_; }
  double screen_scan_step() const { return screen_scan_step_; }
  /// "NAME lower" / "NAME upper" for every gene of `genes` within 0.5 % of its gene-space
  /// range of a bound (on a log gene: 0.03 decades of a 6-decade range).
  std::vector<std::string> AtBound(const Genes& genes) const;

  enum Extra { kLinf, kRms, kControl, kMargin, kDiverged, kMarginRuns, kNumExtras };

 private:
  CaseConfig base_;  // the case with its JSON members emptied: cheap to copy
  ControllerKind kind_;
  std::vector<GeneSpec> tuned_;
  DesiredResponse desired_;
  double screen_scan_step_;            // s, the margin check's scan step in Fitness
  std::vector<double> config_values_;  // the case's values of the tuned gains
  Genes config_genes_;                 // and their gene-space image
};

}  // namespace adaptune::tuner
