#include "adaptune/src/controllers/l1.h"

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/loop_kernel.h"

namespace adaptune::controllers {

template <ReferenceForm kForm>
L1Law<kForm>::L1Law(const CaseConfig& cfg, const LoopCore& core)
    : p_(ParamsOf<L1Law>(cfg)), order_(core.channel.order()) {}

template <ReferenceForm kForm>
std::shared_ptr<const LoopBase> L1Law<kForm>::Make(const CaseConfig& cfg, const PlantParams& truth,
                                                   double tau) {
  if (ParamsOf<L1Law>(cfg).form == PredictorForm::kHedged)
    return MakeLoop<L1Law<ReferenceForm::kHedged>>(cfg, truth, tau);
  return MakeLoop<L1Law<ReferenceForm::kPredictor>>(cfg, truth, tau);
}

template struct L1Law<ReferenceForm::kHedged>;
template struct L1Law<ReferenceForm::kPredictor>;

}  // namespace adaptune::controllers
