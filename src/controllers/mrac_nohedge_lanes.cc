// The batched lockstep kernel of MRAC without hedging (src/loop_lanes.h), in a translation unit of
// its own.
#include "adaptune/src/controllers/mrac_nohedge.h"
#include "adaptune/src/loop_lanes.h"

namespace adaptune {
template void Loop<controllers::MracNoHedge>::RunLanes(const LoopBase* const*,
                                                       const std::vector<double>* const*, int, int,
                                                       const SimOptions&, SimulationResult*) const;
}  // namespace adaptune
