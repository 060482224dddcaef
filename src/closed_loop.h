#pragma once
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/config.h"
#include "adaptune/src/controllers/controller.h"
#include "adaptune/src/controllers/registry.h"

namespace adaptune {

/// The closed loop of one controller with the plant and the input channel, as a Drake Diagram
/// stacks its systems' states: [alpha, q, eI, real channel, the controller's states]. A handle
/// to the loop of the registered controller type (src/loop_kernel.h), built once; immutable
/// and thread-safe, cheap to copy.
class ClosedLoop {
 public:
  /// The loop of `kind` on the case's true plant with the case's pure delay (the desired loop:
  /// DesiredPlant without delay).
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind);
  /// The loop of `kind` on `truth` with pure delay `tau`; design model and gains from cfg. For
  /// the desired kind this is the baseline controller on `truth`.
  ClosedLoop(const CaseConfig& cfg, ControllerKind kind, const PlantParams& truth, double tau);

  ControllerKind kind() const { return kind_; }
  int num_states() const { return impl_->num_states(); }
  double tau() const { return impl_->core().tau; }
  const ShortPeriodPlant& plant() const { return impl_->core().plant; }
  const ReferenceModel& reference() const { return impl_->core().ref; }
  const InputChannel& channel() const { return impl_->core().channel; }
  const LoopBase& impl() const { return *impl_; }

 private:
  ControllerKind kind_;
  std::shared_ptr<const LoopBase> impl_;
};

/// The plant of the desired loop: design coefficients, no pitch break, lambda = 1.
PlantParams DesiredPlant(const CaseConfig& cfg);
/// The desired loop itself (baseline on DesiredPlant, tau = 0).
ClosedLoop DesiredLoop(const CaseConfig& cfg);

}  // namespace adaptune
