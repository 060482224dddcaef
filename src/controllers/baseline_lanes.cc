// The batched lockstep kernel of the baseline controller (src/loop_lanes.h), in a translation unit
// of its own.
#include "adaptune/src/controllers/baseline.h"
#include "adaptune/src/loop_lanes.h"

namespace adaptune {
template void Loop<controllers::Baseline>::RunLanes(const LoopBase* const*,
                                                    const std::vector<double>* const*, int, int,
                                                    const SimOptions&, SimulationResult*) const;
}  // namespace adaptune
