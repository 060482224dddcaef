#pragma once
// MRAC with hedging (docs/model.md section 6; paper eq. 19-21, 33-34):
//   u_c = (u_BL + theta' y*) / lambda_hat,  u_cmd = u_c,  du = eta_hat - u_c
//   y_M' = A_M y_M + b_M r + b lambda_hat du          (the hedged reference model)
// with the update laws and projection of adaptive_law.h. Config section `mrac`.
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/controllers/adaptive_law.h"

namespace adaptune {
class LoopBase;
}

namespace adaptune::controllers {

struct MracParams {
  AdaptiveParams adapt;
  /// The factor of the hedge term, 1 in every config (not a config key): a test sets it to 0
  /// to compare with MRAC without hedging.
  double hedge = 1.0;
};

/// kForm is kHedged, or kHedgedScaled when a test scales the hedge term (Make picks it).
template <ReferenceForm kForm>
struct MracLaw {
  static constexpr const char* kName = "mrac";
  static constexpr const char* kDescription = "MRAC with hedging";
  static constexpr const char* kSection = "mrac";
  static constexpr bool kAdaptive = true;
  using Params = MracParams;
  /// `gamma`, `gamma_lambda`, `sigma_theta`, `sigma_lambda`. @throws ConfigError.
  static Params Read(JsonReader r) {
    Params p;
    p.adapt = ReadAdaptive(r);
    r.Finish();
    return p;
  }
  static Json ToJson(const Params& p) { return adaptune::ToJson(p.adapt); }
  static std::vector<GeneDefault> Genes() { return AdaptiveGenes(kSection); }
  static double* Gain(Params* p, const std::string& path) {
    return AdaptiveGain(&p->adapt, kSection, path);
  }
  static constexpr int States(int order) { return AdaptiveLayout::States(order); }
  static constexpr int ModelStates(int order) { return AdaptiveLayout::ModelStates(order); }
  /// The loop with the form the parameters ask for.
  static std::shared_ptr<const LoopBase> Make(const CaseConfig& cfg, const PlantParams& truth,
                                              double tau);

  MracLaw(const CaseConfig& cfg, const LoopCore& core);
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
    AdaptiveDerivatives<O, kForm, kTied>(core, p_.adapt, p_.hedge, x, r, s, dx);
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
    V hedge;
    int order;
    explicit Lanes(const MracLaw* const* c) : order(c[0]->order_) {
      const AdaptiveParams* p[B];
      for (int j = 0; j < B; ++j) {
        p[j] = &c[j]->p_.adapt;
        hedge[j] = c[j]->p_.hedge;
      }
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
      AdaptiveDerivativesLanes<O, kForm, kTied>(core, adapt, hedge, x, r, s, dx);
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

using Mrac = MracLaw<ReferenceForm::kHedged>;

}  // namespace adaptune::controllers
