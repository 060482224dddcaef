#pragma once
#include <Eigen/Core>
#include <string>

#include "src/baseline.h"
#include "src/config.h"
#include "src/input_channel.h"
#include "src/plant.h"
#include "src/reference_model.h"

namespace adaptune {

/// Which controller closes the loop. kDesired is the baseline on the nominal design plant
/// without pitch break, lambda = 1 and tau = 0 (MODEL.md section 4).
enum class ControllerKind { kDesired, kBaseline, kMrac, kL1 };

/// @throws ConfigError naming `field` unless `name` is desired, baseline, mrac or l1.
ControllerKind ParseController(const std::string& name, const std::string& field = "--controller");
const char* Name(ControllerKind kind);
inline bool IsAdaptive(ControllerKind k) {
  return k == ControllerKind::kMrac || k == ControllerKind::kL1;
}

inline constexpr int kMaxStates = 48;
/// The stacked closed-loop state, as a Drake Diagram stacks its systems' states:
/// [alpha, q, eI, real channel, (modelled channel, yM, theta, lambda_hat, (u_L1))].
using State = Eigen::Matrix<double, kMaxStates, 1>;

/// Every signal of one evaluation of the loop.
struct LoopSignals {
  double nz = 0, q = 0, alpha = 0, eI = 0;
  double eta = 0, eta_rate = 0, eta_hat = 0;
  double u_bl = 0, u_c = 0, u_cmd = 0;
  double nz_m = 0, q_m = 0;  // reference model / predictor outputs
  double lambda_hat = 1.0;
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();
};

/// The closed loop of one controller with the plant and the input channel. Immutable and
/// thread-safe: the state lives in the caller's vector.
class ClosedLoop {
 public:
  /// The loop of `kind` on the case's true plant with the case's pure delay.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind);
  /// The loop of `kind` on `truth` with pure delay `tau`; design model and gains from cfg.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth, double tau);

  ControllerKind kind() const { return kind_; }
  int num_states() const { return n_; }
  double tau() const { return tau_; }
  const ShortPeriodPlant& plant() const { return plant_; }
  const ReferenceModel& reference() const { return ref_; }
  const InputChannel& channel() const { return channel_; }

  State InitialState() const;
  /// Signals at state x and command r (everything except eta_rate).
  void Evaluate(const State& x, double r, LoopSignals* s) const;
  /// State derivatives; `u_real` is the input to the real channel (u_cmd when tau = 0, the
  /// delayed record otherwise). Fills s->eta_rate.
  void Derivatives(const State& x, double r, double u_real, LoopSignals* s, State* dx) const;
  /// Clips the adaptive parameters into their projection sets.
  void Project(State* x) const;

 private:
  ControllerKind kind_;
  ShortPeriodPlant plant_;
  BaselineController baseline_;
  InputChannel channel_;
  ReferenceModel ref_;
  AdaptiveParams adapt_;
  double k_ = 0.0;
  PredictorForm form_ = PredictorForm::kHedged;
  Projection projection_;
  double tau_;
  // Offsets into the state vector.
  int i_ch_ = 3, i_model_ = -1, i_ref_ = -1, i_theta_ = -1, i_lambda_ = -1, i_ul1_ = -1, n_ = 0;
};

/// The plant of the desired loop: design coefficients, no pitch break, lambda = 1.
PlantParams DesiredPlant(const CaseConfig& cfg);
/// The desired loop itself (baseline on DesiredPlant, tau = 0).
ClosedLoop DesiredLoop(const CaseConfig& cfg);

}  // namespace adaptune
