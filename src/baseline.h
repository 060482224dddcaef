#pragma once
#include <Eigen/Core>

#include "adaptune/src/json_reader.h"

namespace adaptune {

/// Baseline PI load-factor controller (eq. 32): u_BL = ky' y* + kr r, y* = [nz, q, eI],
/// eI' = r - nz.
struct BaselineParams {
  Eigen::Vector3d ky{5.0e-4, 2.0e-3, -5.0e-4};  // [rad/g, rad/(rad/s), rad/(g s)]
  double kr = 0.0;                              // rad/g
};

BaselineParams ReadBaseline(JsonReader r);
Json ToJson(const BaselineParams& p);

class BaselineController {
 public:
  explicit BaselineController(const BaselineParams& p) : ky_(p.ky), kr_(p.kr) {}
  double Control(const Eigen::Vector3d& y_star, double r) const {
    return ky_.dot(y_star) + kr_ * r;
  }
  static double IntegratorDerivative(double r, double nz) { return r - nz; }
  const Eigen::Vector3d& ky() const { return ky_; }
  double kr() const { return kr_; }

 private:
  Eigen::Vector3d ky_;
  double kr_;
};

}  // namespace adaptune
