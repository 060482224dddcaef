#include "adaptune/tuner/nlopt_algorithms.h"

#include <cmath>
#include <nlopt.hpp>
#include <stdexcept>

namespace adaptune::tuner {
namespace {

// NLopt calls the objective and then each constraint at the same point; one evaluation of the
// problem answers both. The driver is serial (NLopt is), so this memo of the last point is
// plain deterministic bookkeeping.
class Driver {
 public:
  Driver(const Problem& p, int block, GenerationLog from, NloptProgress progress)
      : p_(p), block_(block), from_(std::move(from)), progress_(std::move(progress)) {}

  // The best so far starts as `ind` (whose fitness is already known).
  void StartFrom(const Individual& ind) {
    best_ = ind;
    have_best_ = true;
  }

  const FitnessValue& At(const std::vector<double>& x) {
    if (have_last_ && x == last_.x) return last_.f;
    last_ = {x, SafeFitness(p_, x)};
    have_last_ = true;
    ++evaluations_;
    feasible_in_block_ += last_.f.feasible();
    if (!have_best_ || DebBetter(last_.f, best_.f)) best_ = last_;
    have_best_ = true;
    if (evaluations_ % block_ == 0) Log();
    return last_.f;
  }

  // Flushes a partial last block.
  void Finish() {
    if (evaluations_ % block_ != 0) Log();
  }

  static double Finite(double v) { return std::isfinite(v) ? v : 1e300; }

  NloptOutcome Outcome(std::string reason) const {
    return {best_, evaluations_, std::move(reason), log_};
  }

 private:
  void Log() {
    const long in_block = evaluations_ % block_ == 0 ? block_ : evaluations_ % block_;
    GenerationLog g;
    g.generation = from_.generation + static_cast<int>(log_.size()) + 1;
    g.evaluations = from_.evaluations + evaluations_;
    g.best = best_;
    g.feasible_fraction = static_cast<double>(feasible_in_block_) / in_block;
    g.stall = 0;
    log_.push_back(g);
    feasible_in_block_ = 0;
    if (progress_) progress_(g);
  }

  const Problem& p_;
  int block_;
  GenerationLog from_;
  NloptProgress progress_;
  Individual last_, best_;
  bool have_last_ = false, have_best_ = false;
  long evaluations_ = 0;
  int feasible_in_block_ = 0;
  std::vector<GenerationLog> log_;
};

double Objective(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  return Driver::Finite(static_cast<Driver*>(data)->At(x).J);
}

double Constraint(const std::vector<double>& x, std::vector<double>& /*grad*/, void* data) {
  return Driver::Finite(static_cast<Driver*>(data)->At(x).violation);
}

std::string Reason(nlopt::result r) {
  switch (r) {
    case nlopt::MAXEVAL_REACHED:
      return "max_evaluations";
    case nlopt::MAXTIME_REACHED:
      return "max_time_s";
    case nlopt::XTOL_REACHED:
      return "xtol";
    case nlopt::FTOL_REACHED:
      return "ftol";
    case nlopt::STOPVAL_REACHED:
      return "stopval";
    case nlopt::SUCCESS:
      return "success";
    default:
      return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

std::string Run(nlopt::opt* opt, Genes x) {
  double f = 0.0;
  try {
    return Reason(opt->optimize(x, f));
  } catch (const nlopt::roundoff_limited&) {
    return "nlopt: roundoff limited";
  } catch (const nlopt::forced_stop&) {
    return "nlopt: forced stop";
  } catch (const std::runtime_error& e) {
    return std::string("nlopt: ") + e.what();
  }
}

}  // namespace

NloptOutcome RunIsres(const Problem& p, const Genes& start, int population, long max_evaluations,
                      double max_time_s, std::uint64_t seed, const NloptProgress& progress) {
  const Bounds b = p.Bounds();
  if (max_evaluations <= 0) throw std::invalid_argument("ISRES needs an evaluation budget");
  nlopt::opt opt(nlopt::GN_ISRES, b.size());
  opt.set_lower_bounds(b.lower);
  opt.set_upper_bounds(b.upper);
  Driver d(p, population, GenerationLog{}, progress);
  opt.set_min_objective(Objective, &d);
  opt.add_inequality_constraint(Constraint, &d, 0.0);
  opt.set_population(static_cast<unsigned>(population));
  opt.set_maxeval(static_cast<int>(max_evaluations));
  if (max_time_s > 0) opt.set_maxtime(max_time_s);
  nlopt::srand(static_cast<unsigned long>(seed));
  const std::string reason = Run(&opt, start);
  d.Finish();
  return d.Outcome(reason);
}

NloptOutcome PolishCobyla(const Problem& p, const Individual& start, long max_evaluations,
                          double initial_step, double xtol_abs, double max_time_s, int block,
                          const GenerationLog& log_from, const NloptProgress& progress) {
  const Bounds b = p.Bounds();
  Driver d(p, block, log_from, progress);
  d.StartFrom(start);
  if (max_evaluations <= 0) return d.Outcome("max_evaluations");
  nlopt::opt opt(nlopt::LN_COBYLA, b.size());
  opt.set_lower_bounds(b.lower);
  opt.set_upper_bounds(b.upper);
  opt.set_min_objective(Objective, &d);
  opt.add_inequality_constraint(Constraint, &d, 0.0);
  std::vector<double> step(b.size()), xtol(b.size(), xtol_abs);
  for (int i = 0; i < b.size(); ++i) step[i] = initial_step * (b.upper[i] - b.lower[i]);
  opt.set_initial_step(step);
  opt.set_xtol_abs(xtol);
  // COBYLA evaluates its start point again: NLopt rescales x by the initial steps, so the
  // start comes back an ulp or so away from the GA's point and cannot be recognised.
  opt.set_maxeval(static_cast<int>(max_evaluations));
  if (max_time_s > 0) opt.set_maxtime(max_time_s);
  const std::string reason = Run(&opt, start.x);
  d.Finish();
  return d.Outcome(reason);
}

}  // namespace adaptune::tuner
