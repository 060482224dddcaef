#pragma once
// The worst-case search (docs/model.md section 20): a global optimiser over the uncertainty box
// of `montecarlo.parameters` maximising one objective of one controller, polished by COBYLA, and
// the two references it is judged against: the worst cell of a grid over the same box and the
// worst Monte Carlo sample.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "adaptune/evaluators/monte_carlo.h"
#include "adaptune/tuner/ga.h"
#include "adaptune/tuner/nlopt_algorithms.h"

namespace adaptune::tuner {

/// `montecarlo.worst_case` (configs/README.md). The GA's other options keep GaOptions' defaults
/// (SBX and polynomial mutation).
struct WorstCaseOptions {
  std::string algorithm = "ga";      // "ga" (tuner/ga.h) or "isres" (NLopt GN_ISRES)
  GaOptions ga;                      // population, generations, stall, seed (ISRES: population and
                                     // population x (max_generations + 1) evaluations)
  long polish_evaluations = 80;      // COBYLA from the global search's best; 0: no polish
  double cobyla_initial_step = 0.1;  // of each unit coordinate
  double cobyla_xtol = 1e-4;         // unit coordinates
  int grid_points = 3;               // per parameter of the reference grid (bernoulli: 2)
  long max_grid_cells = 20000;
};

/// @throws ConfigError naming `montecarlo.worst_case.<key>`.
WorstCaseOptions ReadWorstCaseOptions(const MonteCarloParams& mc);
Json ToJson(const WorstCaseOptions& o);

/// The search problem: genes are unit coordinates s in [0, 1]^d of the box
/// (UncertainParameter::FromUnit), J = -objective (the optimisers minimise), no constraint.
/// extras: objective, overshoot, rise80_s, settle5_s, settle1_s, level, J (NaN without the
/// tuning command). A point the case refuses is an evaluation error (ranked last).
class WorstCaseProblem : public Problem {
 public:
  WorstCaseProblem(const CaseConfig& cfg, const MapParams& map, const MonteCarloParams& mc,
                   ControllerKind controller, Objective objective);
  FitnessValue Fitness(const Genes& genes) const override;
  /// Fitness of every point, the same values bit for bit: chunks of BestBatchWidth() points,
  /// each chunk's step runs in the batched kernel's lanes (EvaluatePointBatch), as oneTBB tasks.
  std::vector<FitnessValue> BatchFitness(const std::vector<Genes>& points) const override;
  bool HasBatchFitness() const override { return true; }
  tuner::Bounds Bounds() const override;
  std::string Name() const override;
  std::vector<std::string> GeneNames() const override;
  std::vector<std::string> ExtraNames() const override;
  /// The parameter values of unit coordinates `genes`.
  std::vector<double> Values(const Genes& genes) const;

 private:
  FitnessValue FitnessOf(const DispersedResult& r) const;

  const CaseConfig& cfg_;
  const MapParams& map_;
  const MonteCarloParams& mc_;
  ControllerKind controller_;
  Objective objective_;
};

/// Every point of the reference grid: `points` values per parameter over its box (the ends
/// included; 2 for a bernoulli parameter), the last parameter varying fastest.
/// @throws ConfigError naming `field` when the grid has more than max_cells points.
std::vector<std::vector<double>> BoxGrid(const MonteCarloParams& mc, int points, long max_cells,
                                         const std::string& field);

struct WorstCaseResult {
  DispersedResult worst;  // the best point found, re-evaluated
  double objective = 0.0;
  long evaluations = 0;
  std::string stop_reason;
  std::vector<GenerationLog> log;  // best -objective after each generation / block
  double elapsed_s = 0.0;
};

using WorstCaseProgress = std::function<void(const GenerationLog&)>;

/// Runs the global search (GA or ISRES, from the box's centre as one initial point), then
/// COBYLA from its best, then one evaluation with every unit coordinate within 1e-3 of a face
/// moved onto it (kept if worse: COBYLA stops within its tolerance short of a bound). Deterministic
/// for a seed whatever `threads` (the GA evaluates each generation in parallel; ISRES and COBYLA
/// are serial).
WorstCaseResult SearchWorstCase(const CaseConfig& cfg, const MapParams& map,
                                const MonteCarloParams& mc, ControllerKind controller,
                                Objective objective, const WorstCaseOptions& options, int threads,
                                const WorstCaseProgress& progress = {});

}  // namespace adaptune::tuner
