#pragma once
#include "adaptune/tuner/problem.h"

namespace adaptune::tuner {

/// Constrained test problems with known optima from the CEC 2006 suite (Liang et al.,
/// "Problem definitions and evaluation criteria for the CEC 2006 special session on
/// constrained real-parameter optimization"). Inequalities g_i(x) <= 0; the violation is
/// sum_i max(0, g_i(x)).
enum class Cec2006Id { kG06, kG08, kG24 };

class Cec2006 final : public Problem {
 public:
  explicit Cec2006(Cec2006Id id) : id_(id) {}
  FitnessValue Fitness(const Genes& x) const override;
  tuner::Bounds Bounds() const override;
  std::string Name() const override;
  /// The best known objective value and point.
  double optimum() const;
  Genes optimum_point() const;

 private:
  Cec2006Id id_;
};

}  // namespace adaptune::tuner
