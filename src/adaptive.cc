#include "adaptune/src/adaptive.h"

#include <algorithm>

namespace adaptune {

AdaptiveParams ReadAdaptive(JsonReader& r) {
  AdaptiveParams p;
  p.gamma = r.Vector3("gamma");
  for (int i = 0; i < 3; ++i) {
    const std::string path = r.PathOf("gamma") + "[" + std::to_string(i) + "]";
    Require(p.gamma[i] >= 0.0, path, p.gamma[i], path + " >= 0");
  }
  p.gamma_lambda = r.NonNegative("gamma_lambda");
  // Version 1 of the case had one `sigma` for both laws; it cannot keep the paper's leakage
  // rate for both at this project's scaling, so it is refused with the names that replace it.
  RequireThat(!r.Has("sigma"), r.PathOf("sigma"),
              "replaced by " + r.PathOf("sigma_theta") + " and " + r.PathOf("sigma_lambda") +
                  " (case version 2; both = 0.01 gives the version-1 behaviour)");
  p.sigma_theta = r.NonNegative("sigma_theta");
  p.sigma_lambda = r.NonNegative("sigma_lambda");
  return p;
}

L1Params ReadL1(JsonReader r) {
  L1Params p;
  p.adapt = ReadAdaptive(r);
  p.k = r.Positive("k");
  // A filter far beyond any actuator's bandwidth; the L1 norms of l1cond lose their accuracy
  // (and then fail) for k of 1e20 and more.
  Require(p.k <= 1e9, r.PathOf("k"), p.k, r.PathOf("k") + " <= 1e9 rad/s");
  p.form = r.Choice("form", {"hedged", "predictor"}) == "hedged" ? PredictorForm::kHedged
                                                                 : PredictorForm::kPredictor;
  r.Finish();
  return p;
}

ProjectionParams ReadProjection(JsonReader r) {
  ProjectionParams p;
  p.theta_max = r.Vector3("theta_max");
  for (int i = 0; i < 3; ++i) {
    const std::string path = r.PathOf("theta_max") + "[" + std::to_string(i) + "]";
    Require(p.theta_max[i] > 0.0, path, p.theta_max[i], path + " > 0");
  }
  p.lambda_min = r.Positive("lambda_min");
  p.lambda_max = r.Positive("lambda_max");
  Require(p.lambda_min < p.lambda_max, r.PathOf("lambda_min"), p.lambda_min,
          r.PathOf("lambda_min") + " < " + r.PathOf("lambda_max") +
              " (= " + FormatNumber(p.lambda_max) + ")");
  RequireThat(p.lambda_min <= 1.0 && 1.0 <= p.lambda_max, r.path(),
              "the initial lambda_hat = 1 must lie in [lambda_min, lambda_max]");
  r.Finish();
  return p;
}

Json ToJson(const AdaptiveParams& p) {
  return Json{{"gamma", {p.gamma[0], p.gamma[1], p.gamma[2]}},
              {"gamma_lambda", p.gamma_lambda},
              {"sigma_theta", p.sigma_theta},
              {"sigma_lambda", p.sigma_lambda}};
}

Json ToJson(const L1Params& p) {
  Json j = ToJson(p.adapt);
  j["k"] = p.k;
  j["form"] = p.form == PredictorForm::kHedged ? "hedged" : "predictor";
  return j;
}

Json ToJson(const ProjectionParams& p) {
  return Json{{"theta_max", {p.theta_max[0], p.theta_max[1], p.theta_max[2]}},
              {"lambda_min", p.lambda_min},
              {"lambda_max", p.lambda_max}};
}

}  // namespace adaptune
