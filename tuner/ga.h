#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"
#include "adaptune/tuner/problem.h"

namespace adaptune::tuner {

enum class CrossoverKind { kSbx, kScattered, kHeuristic };
enum class MutationKind { kPolynomial, kUniform };

/// Options of the real-coded genetic algorithm, with the behaviour of MATLAB's `ga`:
/// each generation keeps the `ceil(elite_fraction * population)` best individuals with their
/// stored fitness, fills round(crossover_fraction * (population - elites)) places with
/// crossover children of two tournament winners and the rest with mutation children of one.
/// Tournaments compare by Deb's rules (DebBetter). Config keys are `tuner.<field>`.
struct GaOptions {
  int population = 50;
  int max_generations = 60;          // generations after the initial population
  int max_stall_generations = 15;    // 0: never stop on stall
  double function_tolerance = 1e-6;  // relative improvement that resets the stall count
  long max_evaluations = 0;          // 0: no evaluation budget
  double max_time_s = 0.0;           // s of wall time; 0: no limit (not reproducible)
  std::uint64_t seed = 1;
  double elite_fraction = 0.05;
  double crossover_fraction = 0.8;
  int tournament_size = 2;
  CrossoverKind crossover = CrossoverKind::kSbx;
  double sbx_eta = 15.0;         // SBX distribution index
  double heuristic_ratio = 1.2;  // heuristic crossover: child = worse + ratio (better - worse)
  MutationKind mutation = MutationKind::kPolynomial;
  double mutation_eta = 20.0;          // polynomial-mutation distribution index
  double mutation_probability = 0.25;  // per gene of a mutation child (one gene always mutates)

  int elite_count() const;
  int crossover_count() const;
  int children_per_generation() const { return population - elite_count(); }
  /// @throws ConfigError naming `prefix.field` for the first violated rule.
  void Validate(const std::string& prefix = "tuner") const;
};

/// Reads the GA keys of the `tuner` object (the reader keeps track of what it read).
GaOptions ReadGaOptions(JsonReader& r);
Json ToJson(const GaOptions& o);
const char* Name(CrossoverKind k);
const char* Name(MutationKind k);

struct Individual {
  Genes x;
  FitnessValue f;
  bool operator==(const Individual&) const = default;
};

/// One row of the log: the population after a generation (0 = the initial population).
struct GenerationLog {
  int generation = 0;
  long evaluations = 0;  // cumulative
  Individual best;       // by Deb's rules
  double feasible_fraction = 0.0;
  int stall = 0;
  bool operator==(const GenerationLog&) const = default;
};

/// Everything the GA needs to continue: what a checkpoint stores. `elapsed_s` is wall time
/// (informative only; never part of a comparison).
struct GaState {
  std::uint64_t seed = 0;  // GaOptions::seed of the run that drew the initial population
  int generation = 0;
  long evaluations = 0;
  std::vector<Individual> population;
  std::string rng;  // Rng::State()
  int stall = 0;
  FitnessValue stall_reference;  // the best when the stall count was last reset
  std::vector<GenerationLog> log;
  std::string stop_reason;  // set when Evolve returns
  double elapsed_s = 0.0;
  /// Children whose genes repeat an individual of Evolve's starting population or one it
  /// evaluated (its FitnessArchive): counted in `evaluations`, not simulated again.
  /// Informative, as elapsed_s: not checkpointed, so a resumed run counts from its resume.
  long reused = 0;
};

/// Indices of `pop` from best to worst by Deb's rules; ties keep index order.
std::vector<int> RankOrder(const std::vector<Individual>& pop);

/// The genetic algorithm (pagmo style: options with an explicit seed, Evolve const). Every
/// random draw happens in the calling thread, before the batch of children is evaluated, so
/// the result does not depend on the evaluator's thread count.
class Ga {
 public:
  /// @throws ConfigError if the options are invalid.
  explicit Ga(GaOptions options);
  const GaOptions& options() const { return options_; }

  /// Draws the initial population uniformly in the bounds (the first `seeds` replace the
  /// first individuals) and evaluates it: generation 0.
  /// @throws std::invalid_argument if a seed point lies outside the bounds.
  GaState Initialize(const Problem& p, const BatchEvaluator& eval,
                     const std::vector<Genes>& seeds = {}) const;

  using Callback = std::function<void(const GaState&)>;
  /// Runs generations until a stopping rule holds (checked before each generation, in the
  /// order max_generations, max_stall_generations, max_evaluations (the next generation would
  /// exceed it), max_time_s) and sets stop_reason. `after_generation` is called after each.
  GaState Evolve(const Problem& p, GaState state, const BatchEvaluator& eval,
                 const Callback& after_generation = {}) const;

  /// The stopping rule that holds for `state`, or "".
  std::string StopReason(const GaState& state, double elapsed_s) const;

 private:
  GaOptions options_;
};

/// True if `now` improves on `ref` by more than `tol` (relative, floor 1) under Deb's rules.
bool SignificantlyBetter(const FitnessValue& now, const FitnessValue& ref, double tol);

class Rng;
/// The variation operators' kernels that the GA and NSGA-II share (Deb's reference code):
/// SBX's spread factor beta_q for a uniform draw `u` and the bound-distance ratio `beta`, and
/// the bounded polynomial mutation of one gene y in [lo, hi] (one draw; y unchanged, and no
/// draw, when hi <= lo).
double SbxSpread(double u, double beta, double eta);
double PolynomialMutation(double y, double lo, double hi, double eta, Rng* rng);

}  // namespace adaptune::tuner
