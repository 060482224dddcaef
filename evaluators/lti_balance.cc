#include "adaptune/evaluators/lti_balance.h"

#include <cmath>

namespace adaptune {

Eigen::VectorXd BalanceInPlace(Eigen::MatrixXd* A) {
  const int n = static_cast<int>(A->rows());
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  bool done = false;
  for (int sweep = 0; sweep < 100 && !done; ++sweep) {
    done = true;
    for (int i = 0; i < n; ++i) {
      double c = 0.0, r = 0.0;
      for (int j = 0; j < n; ++j) {
        if (j == i) continue;
        c += std::abs((*A)(j, i));
        r += std::abs((*A)(i, j));
      }
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      while (c < r / 2.0) {
        c *= 2.0;
        r /= 2.0;
        f *= 2.0;
      }
      while (c >= r * 2.0) {
        c /= 2.0;
        r *= 2.0;
        f /= 2.0;
      }
      // c and r are now the scaled column and row norms; scale only for a real improvement.
      if (c + r < 0.95 * s) {
        done = false;
        d[i] *= f;
        A->row(i) /= f;
        A->col(i) *= f;
      }
    }
  }
  return d;
}

StateSpace Balance(const StateSpace& sys) {
  StateSpace b = sys;
  if (b.states() == 0) return b;
  const Eigen::VectorXd d = BalanceInPlace(&b.A);
  b.B = d.cwiseInverse().asDiagonal() * sys.B;
  b.C = sys.C * d.asDiagonal();
  return b;
}

}  // namespace adaptune
