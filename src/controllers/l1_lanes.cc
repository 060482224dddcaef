// The batched lockstep kernel of L1 (both predictor forms) (src/loop_lanes.h), in a translation
// unit of its own.
#include "adaptune/src/controllers/l1.h"
#include "adaptune/src/loop_lanes.h"

namespace adaptune {
template void Loop<controllers::L1Law<controllers::ReferenceForm::kHedged>>::RunLanes(
    const LoopBase* const*, const std::vector<double>* const*, int, int, const SimOptions&,
    SimulationResult*) const;
template void Loop<controllers::L1Law<controllers::ReferenceForm::kPredictor>>::RunLanes(
    const LoopBase* const*, const std::vector<double>* const*, int, int, const SimOptions&,
    SimulationResult*) const;
}  // namespace adaptune
