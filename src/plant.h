#pragma once
#include <Eigen/Core>

#include "adaptune/src/json_reader.h"

namespace adaptune {

template <int B>
struct CoreLanes;

/// Short-period coefficients (paper Table 1). Used both for the true plant and, in
/// `DesignModel`, for the controllers' nominal model.
struct ShortPeriodCoefficients {
  double Za = -0.704;  // 1/s
  double Zq = 0.0;     // -
  double Ma = -0.484;  // 1/s^2
  double Mq = -0.654;  // 1/s
  double Ze = -1.423;  // 1/s
  double Me = -77.38;  // 1/s^2
};

/// The true aircraft: coefficients, control effectiveness and pitch break (eq. 29-31).
struct PlantParams {
  ShortPeriodCoefficients coef;
  double V = 253.7;                 // m/s
  double g = 9.81;                  // m/s^2
  double lambda = 1.0;              // control effectiveness, multiplies eta
  bool pitch_break = true;          // f(alpha) on or off
  double alpha_break_deg = 1.5;     // deg
  double pitch_break_Ma0 = -0.484;  // 1/s^2, nominal Ma that scales f (does not move on grids)
  double eta_bias = 0.0;            // rad, constant elevator bias: a matched input disturbance
};

PlantParams ReadPlant(JsonReader r);
ShortPeriodCoefficients ReadCoefficients(JsonReader& r);
Json ToJson(const PlantParams& p);

/// Short-period dynamics with pitch break (eq. 29-31), states x = [alpha (rad), q (rad/s)]:
///   alpha' = Za alpha + (1 + Zq) q + Ze lambda (eta + d)
///   q'     = Ma alpha + Mq q + Me lambda (eta + d) + f(alpha)
///   nz     = -(V/g) (Za alpha + Ze lambda (eta + d))      (g)
/// with f(alpha) = -2 Ma0 (alpha - alpha_b) for alpha >= alpha_b, else 0, and d = eta_bias, a
/// constant matched input disturbance (0 in the paper case). Each eta term is formed as
/// (the rest + Ze lambda d) + Ze lambda eta: the bias term is added before eta is known, off the
/// simulator's critical path, which ends in eta. A zero bias is held as -0.0, and x + (-0.0) is x
/// for every x, -0.0 included, so with d = 0 every number is the one of the model without d.
class ShortPeriodPlant {
  template <int B>
  friend struct CoreLanes;  // the batched kernel gathers the numbers (src/lanes.h)

 public:
  explicit ShortPeriodPlant(const PlantParams& p);

  /// Pitch-break moment f(alpha) in rad/s^2 (0 when the break is off).
  double PitchBreak(double alpha) const {
    return (pitch_break_ && alpha >= alpha_b_) ? -2.0 * Ma0_ * (alpha - alpha_b_) : 0.0;
  }
  /// Same f(alpha) regardless of whether the break is switched on.
  double PitchBreakShape(double alpha) const {
    return alpha >= alpha_b_ ? -2.0 * Ma0_ * (alpha - alpha_b_) : 0.0;
  }
  double AlphaRate(double alpha, double q, double eta) const {
    return ((c_.Za * alpha + (1.0 + c_.Zq) * q) + ze_bias_) + ze_lambda_ * eta;
  }
  double PitchRate(double alpha, double q, double eta) const {
    return ((c_.Ma * alpha + c_.Mq * q + PitchBreak(alpha)) + me_bias_) + me_lambda_ * eta;
  }
  /// Load factor in g. The eta term comes last: it is the end of the simulator's critical path.
  double LoadFactor(double alpha, double eta) const {
    return (nz_alpha_ * alpha + nz_bias_) + nz_eta_ * eta;
  }
  const ShortPeriodCoefficients& coefficients() const { return c_; }
  double v_over_g() const { return v_over_g_; }
  double lambda() const { return lambda_; }

 private:
  ShortPeriodCoefficients c_;
  double v_over_g_;
  double lambda_;
  bool pitch_break_;
  double alpha_b_;
  double Ma0_;
  // Products that every evaluation needs, formed once; the *_bias_ are the eta terms' factor
  // times eta_bias (-0.0 when eta_bias is 0).
  double ze_lambda_, me_lambda_, nz_alpha_, nz_eta_;
  double ze_bias_, me_bias_, nz_bias_;
};

}  // namespace adaptune
