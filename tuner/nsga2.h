#pragma once
// NSGA-II (Deb, Pratap, Agarwal, Meyarivan 2002), written here rather than taken from pagmo2.
// Why not pagmo's `nsga2` (Debian libpagmo-dev 2.18): its operators draw from
// std::uniform_real_distribution, whose algorithm the C++ standard leaves to the library, so a
// seed would not give the same front everywhere; its batch evaluation goes through pagmo's own
// bfe and its state through Boost serialisation, while `tune` evaluates with oneTBB
// (BatchEvaluator: the result independent of the thread count) and checkpoints to its own
// checksummed JSON. The algorithm is short; here every draw comes from tuner::Rng in the
// calling thread before a generation's batch is evaluated, as in the GA, so the same seed gives
// the same population whatever the thread count, and a state written after generation k and
// read back continues exactly as an uninterrupted run. Operators as in pagmo's nsga2 and Deb's
// reference C code: binary tournaments by crowded comparison, SBX with probability
// `crossover_probability` (each gene crossed with probability 1/2), polynomial mutation of each
// gene with probability `mutation_probability`.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"
#include "adaptune/tuner/problem.h"

namespace adaptune::tuner {

/// A problem with several objectives, all minimised (a maximised quantity enters negated).
/// Evaluate must be thread-safe, as Problem::Fitness.
class MultiObjectiveProblem {
 public:
  virtual ~MultiObjectiveProblem() = default;
  struct Value {
    std::vector<double> objectives;  // ObjectiveNames().size() values, minimised
    std::vector<double> extras;      // ExtraNames().size() by-products kept with the point
  };
  virtual Value Evaluate(const Genes& genes) const = 0;
  /// Evaluate of every point, the same values, for a problem that shares work across points
  /// (Problem::BatchFitness). Called only when HasEvaluateBatch(); the default runs Evaluate.
  virtual std::vector<Value> EvaluateBatch(const std::vector<Genes>& points) const;
  virtual bool HasEvaluateBatch() const { return false; }
  virtual tuner::Bounds Bounds() const = 0;
  virtual std::string Name() const = 0;
  virtual std::vector<std::string> GeneNames() const;
  virtual std::vector<std::string> ObjectiveNames() const = 0;
  virtual std::vector<std::string> ExtraNames() const { return {}; }
};

/// One member of the population. `f` are the minimised objectives (+inf when the evaluation
/// threw or gave NaN: such a point is dominated by every finite one), `error` what it threw.
struct MoIndividual {
  Genes x;
  std::vector<double> f;
  std::vector<double> extras;
  std::string error;
  bool operator==(const MoIndividual&) const = default;
};

/// Options (config keys `pareto.<field>`).
struct Nsga2Options {
  int population = 40;
  int max_generations = 30;  // generations after the initial population
  std::uint64_t seed = 1;
  double crossover_probability = 0.9;
  double sbx_eta = 15.0;
  double mutation_eta = 20.0;
  double mutation_probability = 0.25;  // per gene
  /// @throws ConfigError naming `prefix.field` for the first violated rule.
  void Validate(const std::string& prefix = "pareto") const;
};

/// One row of the log: after generation `generation` (0 = the initial population).
struct Nsga2Log {
  int generation = 0;
  long evaluations = 0;
  int front_size = 0;  // members of the first non-dominated front
  bool operator==(const Nsga2Log&) const = default;
};

/// Everything needed to continue: what a checkpoint stores (elapsed_s is timing, informative).
struct Nsga2State {
  std::uint64_t seed = 0;
  int generation = 0;
  long evaluations = 0;
  std::vector<MoIndividual> population;
  std::string rng;  // Rng::State()
  std::vector<Nsga2Log> log;
  double elapsed_s = 0.0;
  /// Children whose genes repeat a point of Evolve's starting population or one it evaluated
  /// (its FitnessArchive): counted in `evaluations`, not simulated again. Informative, as
  /// elapsed_s: not checkpointed, not compared.
  long reused = 0;
  bool operator==(const Nsga2State& o) const {
    return seed == o.seed && generation == o.generation && evaluations == o.evaluations &&
           population == o.population && rng == o.rng && log == o.log;
  }
};

/// a Pareto-dominates b (minimisation): no worse in every objective, better in one. NaN counts
/// as +inf.
bool Dominates(const std::vector<double>& a, const std::vector<double>& b);

/// Fast non-dominated sorting: the fronts as lists of indices of `f`, first front first, each
/// in ascending index order.
std::vector<std::vector<int>> NonDominatedFronts(const std::vector<std::vector<double>>& f);

/// Crowding distance of the members `front` (indices of `f`): per objective, the members sorted
/// by it (ties by index) get (next - previous) / (max - min) added, the two ends +inf; an
/// objective with max == min adds nothing. In the order of `front`.
std::vector<double> CrowdingDistance(const std::vector<std::vector<double>>& f,
                                     const std::vector<int>& front);

/// The hypervolume (Lebesgue measure) of the region dominated by `points` and bounded by `ref`
/// (minimisation): points that do not strictly dominate `ref` in every objective add nothing.
/// Exact: a sweep for 2 objectives, slicing along the last objective above (HSO).
double Hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& ref);

/// Inverted generational distance: mean over `reference` of the Euclidean distance to the
/// nearest of `points`.
double Igd(const std::vector<std::vector<double>>& points,
           const std::vector<std::vector<double>>& reference);

/// Indices of the members of the first non-dominated front of `pop`, duplicates (equal
/// objective vectors) kept once (the lowest index), sorted by the first objective (ties by
/// index).
std::vector<int> FirstFront(const std::vector<MoIndividual>& pop);

class Nsga2 {
 public:
  /// @throws ConfigError if the options are invalid.
  explicit Nsga2(Nsga2Options options);
  const Nsga2Options& options() const { return options_; }

  /// Draws the initial population uniformly in the bounds (the first `seeds` replace the first
  /// individuals) and evaluates it with `eval`: generation 0.
  /// @throws std::invalid_argument if a seed point has the wrong size or lies outside the bounds.
  Nsga2State Initialize(const MultiObjectiveProblem& p, const BatchEvaluator& eval,
                        const std::vector<Genes>& seeds = {}) const;

  using Callback = std::function<void(const Nsga2State&)>;
  /// Runs generations until state.generation == max_generations; `after_generation` is called
  /// after each.
  /// @throws std::invalid_argument if the state does not fit the problem and options.
  Nsga2State Evolve(const MultiObjectiveProblem& p, Nsga2State state, const BatchEvaluator& eval,
                    const Callback& after_generation = {}) const;

 private:
  Nsga2Options options_;
};

/// One point of `p` as BatchEvaluator evaluates it (objectives, then extras, in the
/// FitnessValue's extras), both sides encoded (EncodeGenes, EncodeFitness): what an MPI rank
/// serving a front's batches computes.
std::string EvaluateEncoded(const MultiObjectiveProblem& p, const std::string& genes);

/// Evaluates `points` with the thread-count-independent BatchEvaluator; an exception gives +inf
/// objectives, NaN extras and the message in `error`, and a NaN objective becomes +inf. With
/// `archive`, a point it holds, or that repeats an earlier one of `points`, is not evaluated again
/// (FitnessArchive::Evaluate), and the values evaluated are kept in it.
std::vector<MoIndividual> EvaluateAll(const MultiObjectiveProblem& p, const BatchEvaluator& eval,
                                      std::vector<Genes> points, FitnessArchive* archive = nullptr);

/// The state as JSON (doubles through ExactNumber, so that it reads back bit for bit; elapsed_s
/// left out: the caller keeps timing apart), and back: every key required, no unknown key,
/// integers in range. It does not know the problem: the caller checks sizes and bounds.
/// @throws ConfigError naming the element below `path`.
Json ToJson(const Nsga2State& s);
Nsga2State Nsga2StateFromJson(const Json& j, const std::string& path);

/// The checks between a state read back and the run that resumes it: population size, gene,
/// objective and extra counts, genes finite and inside the bounds, counters consistent
/// (evaluations = population * (generation + 1), one log entry per generation, generation <=
/// max_generations), the seed equal to the options', the RNG state well-formed.
/// @throws ConfigError naming `path` and the field.
void CheckState(const Nsga2State& s, const MultiObjectiveProblem& p, const Nsga2Options& o,
                const std::string& path);

}  // namespace adaptune::tuner
