// The batched lockstep kernel of MRAC with hedging (both forms) (src/loop_lanes.h), in a
// translation unit of its own.
#include "adaptune/src/controllers/mrac.h"
#include "adaptune/src/loop_lanes.h"

namespace adaptune {
template void Loop<controllers::MracLaw<controllers::ReferenceForm::kHedged>>::RunLanes(
    const LoopBase* const*, const std::vector<double>* const*, int, int, const SimOptions&,
    SimulationResult*) const;
template void Loop<controllers::MracLaw<controllers::ReferenceForm::kHedgedScaled>>::RunLanes(
    const LoopBase* const*, const std::vector<double>* const*, int, int, const SimOptions&,
    SimulationResult*) const;
}  // namespace adaptune
