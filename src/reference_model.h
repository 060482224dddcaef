#pragma once
#include <Eigen/Core>

#include "src/baseline.h"
#include "src/plant.h"

namespace adaptune {

/// The reference model (MODEL.md section 5): the nominal closed loop without input dynamics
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

/// Solves A' P + P A = -Q for P (dense Kronecker form; n = 3).
Eigen::Matrix3d SolveLyapunov(const Eigen::Matrix3d& A, const Eigen::Matrix3d& Q);

}  // namespace adaptune
