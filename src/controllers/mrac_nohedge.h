#pragma once
// MRAC without hedging: the law of MRAC with hedging (mrac.h) with the reference model not
// hedged, y_M' = A_M y_M + b_M r (no b lambda_hat du term), so that the reference model does
// not see the control deficiency of the input channel. The comparison the paper implies but
// does not show: what hedging buys. Config section `mrac_nohedge` (the keys of `mrac`).
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/controllers/adaptive_law.h"

namespace adaptune::controllers {

struct MracNoHedge {
  static constexpr const char* kName = "mrac_nohedge";
  static constexpr const char* kDescription = "MRAC without hedging";
  static constexpr const char* kSection = "mrac_nohedge";
  static constexpr bool kAdaptive = true;
  using Params = AdaptiveParams;
  /// `gamma`, `gamma_lambda`, `sigma_theta`, `sigma_lambda`. @throws ConfigError.
  static Params Read(JsonReader r) {
    Params p = ReadAdaptive(r);
    r.Finish();
    return p;
  }
  static Json ToJson(const Params& p) { return adaptune::ToJson(p); }
  static std::vector<GeneDefault> Genes() { return AdaptiveGenes(kSection); }
  static double* Gain(Params* p, const std::string& path) {
    return AdaptiveGain(p, kSection, path);
  }
  static constexpr int States(int order) { return AdaptiveLayout::States(order); }
  static constexpr int ModelStates(int order) { return AdaptiveLayout::ModelStates(order); }

  MracNoHedge(const CaseConfig& cfg, const LoopCore& core);
  void Initial(double* xc) const { InitialAdaptive(xc, order_); }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Evaluate(const LoopCore& core, const double* x, double r,
                                              LoopSignals* s) const {
    EvaluateAdaptive<O, kTied>(core, x, r, s);
    s->u_cmd = s->u_c;
  }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Derivatives(const LoopCore& core, const double* x, double r,
                                                 LoopSignals* s, double* dx) const {
    AdaptiveDerivatives<O, ReferenceForm::kUnhedged, kTied>(core, p_, 0.0, x, r, s, dx);
  }
  template <int O>
  [[gnu::always_inline]] inline void AfterStep(const LoopCore& core, double* x, int, double) const {
    ProjectAdaptive<O>(core, x);
  }

  /// The same for B lanes, each with its own gains (src/lanes.h).
  template <int B>
  struct Lanes {
    using V = lanes::Vec<B>;
    AdaptiveLanes<B> adapt;
    int order;
    explicit Lanes(const MracNoHedge* const* c) : order(c[0]->order_) {
      const AdaptiveParams* p[B];
      for (int j = 0; j < B; ++j) p[j] = &c[j]->p_;
      adapt = AdaptiveLanes<B>::Gather(p);
    }
    void Initial(V* xc) const { xc[order + 6] = lanes::Splat<B>(1.0); }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Evaluate(const CoreLanes<B>& core, const V* x, V r,
                                         SignalLanes<B>* s) const {
      EvaluateAdaptiveLanes<O, kTied>(core, x, r, s);
      s->u_cmd = s->u_c;
    }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Derivatives(const CoreLanes<B>& core, const V* x, V r,
                                            SignalLanes<B>* s, V* dx) const {
      AdaptiveDerivativesLanes<O, ReferenceForm::kUnhedged, kTied>(core, adapt, V{}, x, r, s, dx);
    }
    template <int O>
    [[gnu::always_inline]] void AfterStep(const CoreLanes<B>& core, V* x, int, double) const {
      ProjectAdaptiveLanes<O>(core, x);
    }
  };

 private:
  Params p_;
  int order_;
};

}  // namespace adaptune::controllers
