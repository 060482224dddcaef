#include "adaptune/src/reference_model.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace adaptune {

ReferenceModel ReferenceModel::Build(const ShortPeriodCoefficients& d, double v_over_g,
                                     const BaselineParams& bl, const Eigen::Matrix3d& Q0) {
  RequireThat((Q0 - Q0.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * (1.0 + Q0.norm()),
              "reference.Q0", "must be symmetric");
  Eigen::LLT<Eigen::Matrix3d> llt(Q0);
  RequireThat(llt.info() == Eigen::Success, "reference.Q0", "must be positive definite");

  const double c = -v_over_g * d.Za;
  RequireThat(c != 0.0, "design.Za", "must be non-zero (nz would not depend on alpha)");
  const Eigen::Matrix3d T = Eigen::Vector3d(c, 1.0, 1.0).asDiagonal();
  const Eigen::Matrix3d Tinv = Eigen::Vector3d(1.0 / c, 1.0, 1.0).asDiagonal();
  Eigen::Matrix3d A_ext;
  A_ext << d.Za, 1.0 + d.Zq, 0.0, d.Ma, d.Mq, 0.0, -c, 0.0, 0.0;
  const Eigen::Vector3d b_ext(d.Ze, d.Me, 0.0);

  ReferenceModel m;
  m.A_M = T * (A_ext + b_ext * bl.ky.transpose() * T) * Tinv;
  m.b = T * b_ext;
  m.b_M = T * (b_ext * bl.kr + Eigen::Vector3d(0.0, 0.0, 1.0));
  const Eigen::Vector3cd eig = m.A_M.eigenvalues();
  for (int i = 0; i < 3; ++i) {
    RequireThat(eig[i].real() < 0.0, "baseline.ky", [&] {
      return "reference model A_M is not Hurwitz (eigenvalue " + FormatNumber(eig[i].real()) +
             " + " + FormatNumber(eig[i].imag()) + "j)";
    });
  }
  m.P = SolveLyapunov(m.A_M, Q0);
  m.Pb = m.P * m.b;
  return m;
}

}  // namespace adaptune
