#include "adaptune/src/plant.h"

#include <cmath>

namespace adaptune {

ShortPeriodCoefficients ReadCoefficients(JsonReader& r) {
  ShortPeriodCoefficients c;
  c.Za = r.Number("Za");
  c.Zq = r.Number("Zq");
  c.Ma = r.Number("Ma");
  c.Mq = r.Number("Mq");
  c.Ze = r.Number("Ze");
  c.Me = r.Number("Me");
  RequireThat(c.Me != 0.0, r.PathOf("Me"), "must be non-zero (the elevator must move q)");
  return c;
}

PlantParams ReadPlant(JsonReader r) {
  PlantParams p;
  p.coef = ReadCoefficients(r);
  p.V = r.Positive("V");
  p.g = r.Positive("g");
  p.lambda = r.Positive("lambda");
  p.pitch_break = r.Bool("pitch_break");
  p.alpha_break_deg = r.Number("alpha_break_deg");
  Require(p.alpha_break_deg > 0 && p.alpha_break_deg < 90, r.PathOf("alpha_break_deg"),
          p.alpha_break_deg, "0 < " + r.PathOf("alpha_break_deg") + " < 90 (deg)");
  p.pitch_break_Ma0 = r.Number("pitch_break_Ma0");
  p.eta_bias = r.Number("eta_bias");
  Require(std::abs(p.eta_bias) <= 0.5, r.PathOf("eta_bias"), p.eta_bias,
          "|" + r.PathOf("eta_bias") + "| <= 0.5 rad");
  r.Finish();
  return p;
}

Json ToJson(const PlantParams& p) {
  return Json{{"Za", p.coef.Za},
              {"Zq", p.coef.Zq},
              {"Ma", p.coef.Ma},
              {"Mq", p.coef.Mq},
              {"Ze", p.coef.Ze},
              {"Me", p.coef.Me},
              {"V", p.V},
              {"g", p.g},
              {"lambda", p.lambda},
              {"pitch_break", p.pitch_break},
              {"alpha_break_deg", p.alpha_break_deg},
              {"pitch_break_Ma0", p.pitch_break_Ma0},
              {"eta_bias", p.eta_bias}};
}

namespace {
// factor * d, or -0.0 for d = 0 (adding -0.0 changes no number, not even the sign of a zero).
double BiasTerm(double factor, double d) { return d == 0.0 ? -0.0 : factor * d; }
}  // namespace

ShortPeriodPlant::ShortPeriodPlant(const PlantParams& p)
    : c_(p.coef),
      v_over_g_(p.V / p.g),
      lambda_(p.lambda),
      pitch_break_(p.pitch_break),
      alpha_b_(p.alpha_break_deg * M_PI / 180.0),
      Ma0_(p.pitch_break_Ma0),
      ze_lambda_(p.coef.Ze * p.lambda),
      me_lambda_(p.coef.Me * p.lambda),
      nz_alpha_(-v_over_g_ * p.coef.Za),
      nz_eta_(-v_over_g_ * p.coef.Ze * p.lambda),
      ze_bias_(BiasTerm(ze_lambda_, p.eta_bias)),
      me_bias_(BiasTerm(me_lambda_, p.eta_bias)),
      nz_bias_(BiasTerm(nz_eta_, p.eta_bias)) {}

}  // namespace adaptune
