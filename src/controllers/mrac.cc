#include "adaptune/src/controllers/mrac.h"

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/loop_kernel.h"

namespace adaptune::controllers {

template <ReferenceForm kForm>
MracLaw<kForm>::MracLaw(const CaseConfig& cfg, const LoopCore& core)
    : p_(ParamsOf<MracLaw>(cfg)), order_(core.channel.order()) {}

template <ReferenceForm kForm>
std::shared_ptr<const LoopBase> MracLaw<kForm>::Make(const CaseConfig& cfg,
                                                     const PlantParams& truth, double tau) {
  if (ParamsOf<MracLaw>(cfg).hedge == 1.0)
    return MakeLoop<MracLaw<ReferenceForm::kHedged>>(cfg, truth, tau);
  return MakeLoop<MracLaw<ReferenceForm::kHedgedScaled>>(cfg, truth, tau);
}

template struct MracLaw<ReferenceForm::kHedged>;
template struct MracLaw<ReferenceForm::kHedgedScaled>;

}  // namespace adaptune::controllers
