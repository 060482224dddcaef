#include "adaptune/src/controllers/baseline.h"

#include "adaptune/src/loop_kernel.h"

namespace adaptune {
template std::shared_ptr<const LoopBase> MakeLoop<controllers::Baseline>(const CaseConfig&,
                                                                         const PlantParams&,
                                                                         double);
}  // namespace adaptune
