// The batched lockstep kernel of L1 with piecewise-constant adaptation (src/loop_lanes.h), in a
// translation unit of its own.
#include "adaptune/src/controllers/l1_pwc.h"
#include "adaptune/src/loop_lanes.h"

namespace adaptune {
template void Loop<controllers::L1Pwc>::RunLanes(const LoopBase* const*,
                                                 const std::vector<double>* const*, int, int,
                                                 const SimOptions&, SimulationResult*) const;
}  // namespace adaptune
