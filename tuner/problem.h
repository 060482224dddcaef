#pragma once
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "adaptune/src/remote_batch.h"

namespace adaptune::tuner {

using Genes = std::vector<double>;

/// One evaluation of a constrained problem: minimise J subject to violation <= 0.
/// `violation` is the total constraint violation (0 when feasible), graded so that an
/// optimiser can rank infeasible points. `extras` are problem-defined by-products kept with
/// the individual (for the tuning problem: the cost terms and the margin), so that the best
/// individual never needs a re-evaluation. `error` is set when the evaluation threw: such an
/// individual gets J = violation = +inf and is ranked last, never fatal.
struct FitnessValue {
  double J = std::numeric_limits<double>::infinity();
  double violation = std::numeric_limits<double>::infinity();
  std::vector<double> extras;
  std::string error;
  bool feasible() const { return violation <= 0.0; }
  bool operator==(const FitnessValue&) const = default;
};

/// Deb's feasibility rules as a strict order: a feasible point beats an infeasible one, two
/// feasible points compare by J, two infeasible ones by violation. NaN counts as +inf.
bool DebBetter(const FitnessValue& a, const FitnessValue& b);

/// A box in gene space.
struct Bounds {
  Genes lower, upper;
  int size() const { return static_cast<int>(lower.size()); }
};

/// A user-defined problem in the shape of pagmo's: Fitness(genes) const, Bounds(), Name().
/// Fitness must be thread-safe (no mutable state): the batch evaluator calls it concurrently.
class Problem {
 public:
  virtual ~Problem() = default;
  /// @param genes a point inside Bounds().
  virtual FitnessValue Fitness(const Genes& genes) const = 0;
  virtual tuner::Bounds Bounds() const = 0;
  virtual std::string Name() const = 0;
  /// Names of the genes (for logs); default x0, x1, ...
  virtual std::vector<std::string> GeneNames() const;
  /// Names of FitnessValue::extras, in order.
  virtual std::vector<std::string> ExtraNames() const { return {}; }
  /// pagmo's batch_fitness: Fitness of every point, the same values, for a problem that shares
  /// work across points (the tuning problem runs its individuals' simulations side by side in
  /// the batched kernel's lanes). It may run oneTBB tasks, and must be thread-safe as Fitness.
  /// Called only when HasBatchFitness(); the default runs Fitness point by point.
  virtual std::vector<FitnessValue> BatchFitness(const std::vector<Genes>& points) const;
  virtual bool HasBatchFitness() const { return false; }
};

/// Evaluates a batch of points, as pagmo's thread_bfe: `threads` = 1 runs a plain loop in the
/// caller's thread, otherwise oneTBB's parallel_for in an arena of that many threads (0 = oneTBB's
/// default). A problem with HasBatchFitness() gets the whole batch in one SafeBatchFitness call
/// in that arena, and spreads its work over the arena's threads itself. Tasks that a Fitness starts
/// run in the same arena, so `threads` bounds them too. Each point's result depends only on that
/// point, so the output is the same whatever the thread count. An exception from Fitness is caught
/// per point and recorded in FitnessValue::error.
///
/// With `remote` (the ranks of an MPI job), the points go there as EncodeGenes and come back as
/// EncodeFitness; the other side evaluates each with SafeFitness on the same problem.
class BatchEvaluator {
 public:
  explicit BatchEvaluator(int threads = 1, RemoteBatch remote = {})
      : threads_(threads), remote_(std::move(remote)) {}
  std::vector<FitnessValue> operator()(const Problem& p, const std::vector<Genes>& points) const;
  int threads() const { return threads_; }

 private:
  int threads_;
  RemoteBatch remote_;
};

/// The fitness values a run has computed, by the exact bits of their genes: what the GA and
/// NSGA-II consult before they evaluate a generation's children. A child that repeats a point
/// already evaluated (a crossover that takes every gene from one parent, a mutation clipped to
/// the bound a parent sits on) is not simulated again. A point's fitness depends on its genes
/// alone (Problem's contract; the batched lanes give every run's bits), so a value from the
/// archive is the value an evaluation would give, bit for bit, and so is everything the run
/// writes. Values with an error are not kept: such a point is evaluated again in a later batch
/// (a repeat within one batch shares the one evaluation).
class FitnessArchive {
 public:
  /// Keeps f as the fitness of x (unless f.error is set; the first value of x stays).
  void Add(const Genes& x, const FitnessValue& f);
  /// The value kept for x, or nullptr.
  const FitnessValue* Find(const Genes& x) const;
  /// The fitness of every point, in order: from the archive where it holds the point or an
  /// earlier point of `points` has the same genes, the rest through `eval` in one batch (in
  /// their order), then kept. Counts the points not evaluated in reused().
  std::vector<FitnessValue> Evaluate(const Problem& p, const BatchEvaluator& eval,
                                     const std::vector<Genes>& points);
  /// Points answered without an evaluation, and points evaluated, over the archive's life.
  long reused() const { return reused_; }
  long evaluated() const { return evaluated_; }
  size_t size() const { return known_.size(); }

 private:
  static std::vector<std::uint64_t> Key(const Genes& x);
  std::map<std::vector<std::uint64_t>, FitnessValue> known_;
  long reused_ = 0, evaluated_ = 0;
};

/// Runs group(begin, end) for the consecutive groups [begin, end) of `size` points (the last
/// one shorter) of [0, n), each a oneTBB task of the current arena: how a BatchFitness spreads a
/// generation over the threads. The points of a group share the batched kernel's lanes; the
/// groups do not wait for one another, so that no thread idles at the end of a group's round of
/// runs while the other group still has work.
void ForEachGroup(size_t n, size_t size, const std::function<void(size_t, size_t)>& group);
/// The group size of the paper problems' BatchFitness: 3 kernels of BestBatchWidth() lanes.
size_t BatchGroupSize();

/// Byte-exact encodings of a point and of its fitness, for RemoteBatch.
std::string EncodeGenes(const Genes& x);
Genes DecodeGenes(const std::string& bytes);
std::string EncodeFitness(const FitnessValue& f);
FitnessValue DecodeFitness(const std::string& bytes);

/// Fitness with exceptions turned into a ranked failure (what BatchEvaluator does per point).
FitnessValue SafeFitness(const Problem& p, const Genes& genes);
/// BatchFitness as SafeFitness does it: NaN J or violation become +inf; if BatchFitness throws,
/// every point is evaluated by SafeFitness, so that a failure is recorded where it belongs
/// (counted by BatchFallbacks()). @throws std::logic_error if BatchFitness returns another
/// number of values than points (a defect of the problem, not of a point).
std::vector<FitnessValue> SafeBatchFitness(const Problem& p, const std::vector<Genes>& points);

}  // namespace adaptune::tuner
