#include "adaptune/src/controllers/mrac_nohedge.h"

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/loop_kernel.h"

namespace adaptune::controllers {

MracNoHedge::MracNoHedge(const CaseConfig& cfg, const LoopCore& core)
    : p_(ParamsOf<MracNoHedge>(cfg)), order_(core.channel.order()) {}

}  // namespace adaptune::controllers

namespace adaptune {
template std::shared_ptr<const LoopBase> MakeLoop<controllers::MracNoHedge>(const CaseConfig&,
                                                                            const PlantParams&,
                                                                            double);
}  // namespace adaptune
