#include "adaptune/src/controllers/l1_pwc.h"

#include <algorithm>
#include <cmath>

#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/loop_kernel.h"

namespace adaptune::controllers {

L1PwcParams L1Pwc::Read(JsonReader r) {
  Params p;
  p.Ts = r.Positive("Ts");
  p.a_s = r.Positive("a_s");
  p.k = r.Positive("k");
  Require(p.k <= 1e9, r.PathOf("k"), p.k, r.PathOf("k") + " <= 1e9 rad/s");
  r.Finish();
  return p;
}

Json L1Pwc::ToJson(const Params& p) { return Json{{"Ts", p.Ts}, {"a_s", p.a_s}, {"k", p.k}}; }

L1Pwc::L1Pwc(const CaseConfig& cfg, const LoopCore& core)
    : p_(ParamsOf<L1Pwc>(cfg)),
      // Rounded half away from zero (2.5 steps -> 3); capped so that the count fits an int.
      M_(static_cast<int>(std::clamp(std::round(p_.Ts / cfg.sim.dt), 1.0, 1e9))),
      T_(M_ * cfg.sim.dt),
      gain_(p_.a_s / std::expm1(p_.a_s * T_)) {
  const Eigen::Vector3d& b = core.ref.b;
  const double bb = b.squaredNorm();
  for (int i = 0; i < 3; ++i) b_unit_[i] = b[i] / bb;
}

}  // namespace adaptune::controllers

namespace adaptune {
template std::shared_ptr<const LoopBase> MakeLoop<controllers::L1Pwc>(const CaseConfig&,
                                                                      const PlantParams&, double);
}  // namespace adaptune
