#pragma once
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// Update-law gains shared by MRAC with hedging and L1 (Section 4, with one sigma per law):
///   theta'      = -Gamma (y* e'Pb + sigma_theta (theta - theta0)),  theta0 = 0
///   lambda_hat' =  gamma_lambda (eta_hat e'Pb - sigma_lambda (lambda_hat - 1))
/// The leakage rates are Gamma_i sigma_theta and gamma_lambda sigma_lambda (1/s). The paper's
/// single sigma = 0.01 with its Gamma of about 250 leaks theta at 2.5 1/s; in this project's
/// units Gamma is about 1e8 times smaller, so sigma_theta = 1e6 keeps that rate (docs/model.md).
struct AdaptiveParams {
  Eigen::Vector3d gamma{1e-6, 1e-6, 1e-6};  // diag(Gamma) for [nz, q, eI]
  double gamma_lambda = 0.01;               // control-effectiveness adaptation gain
  double sigma_theta = 1e6;                 // sigma-modification of theta
  double sigma_lambda = 0.01;               // sigma-modification of lambda_hat
};

/// Which of the two algebraically equal L1 predictor implementations to integrate.
enum class PredictorForm { kHedged, kPredictor };

/// L1 adaptive control (eq. 26-27): the same laws plus the adaptive low-pass filter
/// u_L1' = -k (lambda_hat u_L1 - (u_BL + theta' y*)), bandwidth lambda_hat k rad/s.
struct L1Params {
  AdaptiveParams adapt;
  double k = 20.0;  // rad/s
  PredictorForm form = PredictorForm::kHedged;
};

/// Projection sets: |theta_i| <= theta_max_i, lambda_hat in [lambda_min, lambda_max].
struct ProjectionParams {
  Eigen::Vector3d theta_max{6.5, 3.0, 9.0};
  double lambda_min = 0.3;
  double lambda_max = 5.0;
};

AdaptiveParams ReadAdaptive(JsonReader& r);
L1Params ReadL1(JsonReader r);
ProjectionParams ReadProjection(JsonReader r);
Json ToJson(const AdaptiveParams& p);
Json ToJson(const L1Params& p);
Json ToJson(const ProjectionParams& p);

/// The box projection of Section 6: a derivative that points out of the set at its boundary
/// is zeroed; after each integration step the parameters are clipped back into the set.
class Projection {
 public:
  explicit Projection(const ProjectionParams& p) : p_(p) {}
  static double Limit(double value, double derivative, double lo, double hi) {
    if ((value >= hi && derivative > 0.0) || (value <= lo && derivative < 0.0)) return 0.0;
    return derivative;
  }
  double ThetaDerivative(int i, double theta, double d) const {
    // Inside the set, the common case, in one test (a NaN theta goes on to Limit).
    if (std::abs(theta) < p_.theta_max[i]) return d;
    return Limit(theta, d, -p_.theta_max[i], p_.theta_max[i]);
  }
  double LambdaDerivative(double lambda_hat, double d) const {
    return Limit(lambda_hat, d, p_.lambda_min, p_.lambda_max);
  }
  void Clip(double* theta, double* lambda_hat) const {
    for (int i = 0; i < 3; ++i) theta[i] = std::clamp(theta[i], -p_.theta_max[i], p_.theta_max[i]);
    *lambda_hat = std::clamp(*lambda_hat, p_.lambda_min, p_.lambda_max);
  }
  const ProjectionParams& params() const { return p_; }

 private:
  ProjectionParams p_;
};

}  // namespace adaptune
