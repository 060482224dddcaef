#pragma once
#include <Eigen/Core>
#include <Eigen/LU>

#include "adaptune/src/baseline.h"
#include "adaptune/src/plant.h"

namespace adaptune {

/// The reference model (docs/model.md section 5): the nominal closed loop without input dynamics
/// and without the eta feedthrough, in output coordinates y = [nz, q, eI]. With c = -(V/g) Za,
/// T = diag(c, 1, 1), A_ext = [[Za, 1+Zq, 0], [Ma, Mq, 0], [-c, 0, 0]], b_ext = [Ze, Me, 0]':
///   A_M = T (A_ext + b_ext ky' T) T^-1,  b = T b_ext,  b_M = T (b_ext kr + [0, 0, 1]'),
/// and P solves A_M' P + P A_M = -Q0.
struct ReferenceModel {
  Eigen::Matrix3d A_M;
  Eigen::Vector3d b;
  Eigen::Vector3d b_M;
  Eigen::Matrix3d P;
  Eigen::Vector3d Pb;  // P b, used by every adaptive law

  /// @throws ConfigError if A_M is not Hurwitz or Q0 is not symmetric positive definite.
  static ReferenceModel Build(const ShortPeriodCoefficients& design, double v_over_g,
                              const BaselineParams& baseline, const Eigen::Matrix3d& Q0);
};

/// Solves A' P + P A = -Q for P in the dense Kronecker form
///   vec(A'P + PA) = (I (x) A' + A' (x) I) vec(P)  (column-major vec),
/// symmetrised; for the few states used here (3 for the reference model, a dozen for the L1
/// condition's closed loop). Fixed-size or dynamic Eigen matrices.
template <class Matrix>
Matrix SolveLyapunov(const Matrix& A, const Matrix& Q) {
  constexpr int N = Matrix::RowsAtCompileTime;
  constexpr int NN = N == Eigen::Dynamic ? Eigen::Dynamic : N * N;
  using Square = Eigen::Matrix<double, NN, NN>;
  using Vector = Eigen::Matrix<double, NN, 1>;
  const int n = static_cast<int>(A.rows());
  Square K = Square::Zero(n * n, n * n);
  const Matrix At = A.transpose();
  const Matrix I = Matrix::Identity(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      K.block(n * i, n * j, n, n) += I(i, j) * At;
      K.block(n * i, n * j, n, n) += At(i, j) * I;
    }
  Vector q = -Eigen::Map<const Vector>(Q.data(), n * n);
  Vector p = K.fullPivLu().solve(q);
  Matrix P = Eigen::Map<Matrix>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

}  // namespace adaptune
