#include "adaptune/src/baseline.h"

namespace adaptune {

BaselineParams ReadBaseline(JsonReader r) {
  BaselineParams p;
  p.ky = r.Vector3("ky");
  p.kr = r.Number("kr");
  r.Finish();
  return p;
}

Json ToJson(const BaselineParams& p) {
  return Json{{"ky", {p.ky[0], p.ky[1], p.ky[2]}}, {"kr", p.kr}};
}

}  // namespace adaptune
