#pragma once
// The baseline controller alone (docs/model.md section 3): u_cmd = u_BL = ky' y* + kr r, no
// adaptive states. Its gains live in the case's `baseline` section, which every loop shares.
#include <string>
#include <vector>

#include "adaptune/src/controllers/controller.h"

namespace adaptune::controllers {

struct Baseline {
  static constexpr const char* kName = "baseline";
  static constexpr const char* kDescription = "baseline controller (eq. 32) alone";
  static constexpr const char* kSection = "";
  static constexpr bool kAdaptive = false;
  struct Params {};
  static Params Read(JsonReader r) { return {}; }
  static Json ToJson(const Params&) { return Json::object(); }
  static std::vector<GeneDefault> Genes() { return {}; }
  static double* Gain(Params*, const std::string&) { return nullptr; }
  static constexpr int States(int) { return 0; }
  static constexpr int ModelStates(int) { return 0; }

  Baseline(const CaseConfig&, const LoopCore&) {}
  void Initial(double*) const {}
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Evaluate(const LoopCore&, const double*, double,
                                              LoopSignals* s) const {
    s->u_c = s->u_cmd = s->u_bl;
    s->eta_hat = s->eta;
    s->nz_m = s->q_m = 0.0;
  }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Derivatives(const LoopCore&, const double*, double,
                                                 LoopSignals*, double*) const {}
  template <int O>
  [[gnu::always_inline]] inline void AfterStep(const LoopCore&, double*, int, double) const {}

  /// The same for B lanes (src/lanes.h).
  template <int B>
  struct Lanes {
    using V = lanes::Vec<B>;
    explicit Lanes(const Baseline* const*) {}
    void Initial(V*) const {}
    template <int O, bool kTied>
    [[gnu::always_inline]] void Evaluate(const CoreLanes<B>&, const V*, V,
                                         SignalLanes<B>* s) const {
      s->u_c = s->u_cmd = s->u_bl;
      s->eta_hat = s->eta;
      s->nz_m = s->q_m = lanes::Splat<B>(0.0);
    }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Derivatives(const CoreLanes<B>&, const V*, V, SignalLanes<B>*,
                                            V*) const {}
    template <int O>
    [[gnu::always_inline]] void AfterStep(const CoreLanes<B>&, V*, int, double) const {}
  };
};

}  // namespace adaptune::controllers
