#pragma once
// L1 adaptive control (docs/model.md section 7; paper eq. 22, 26-27): the laws of MRAC with
// hedging plus the adaptive low-pass filter D(s) = 1/s between u_c and the input channel,
//   u_L1' = -k (lambda_hat u_L1 - (u_BL + theta' y*)),   u_cmd = u_L1,
// whose bandwidth is lambda_hat k rad/s; du = eta_hat - u_c still drives the predictor, in the
// hedged reference form (eq. 21) or the predictor written literally (eq. 22). Section `l1`.
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/adaptive.h"
#include "adaptune/src/controllers/adaptive_law.h"

namespace adaptune {
class LoopBase;
}

namespace adaptune::controllers {

/// kForm is kHedged (l1.form = hedged) or kPredictor (predictor); Make picks it.
template <ReferenceForm kForm>
struct L1Law {
  static constexpr const char* kName = "l1";
  static constexpr const char* kDescription = "L1 adaptive control";
  static constexpr const char* kSection = "l1";
  static constexpr bool kAdaptive = true;
  using Params = L1Params;
  /// The adaptive keys of `mrac` plus `k` (rad/s, > 0) and `form` (hedged | predictor).
  static Params Read(JsonReader r) { return ReadL1(std::move(r)); }
  static Json ToJson(const Params& p) { return adaptune::ToJson(p); }
  static std::vector<GeneDefault> Genes() {
    std::vector<GeneDefault> g = AdaptiveGenes(kSection);
    g.push_back({"k", "l1.k", 1.0, 300.0, true});
    return g;
  }
  static double* Gain(Params* p, const std::string& path) {
    if (path == "l1.k") return &p->k;
    return AdaptiveGain(&p->adapt, kSection, path);
  }
  static constexpr int States(int order) { return AdaptiveLayout::States(order) + 1; }
  static constexpr int ModelStates(int order) { return AdaptiveLayout::ModelStates(order); }
  /// The loop with the predictor form the parameters ask for.
  static std::shared_ptr<const LoopBase> Make(const CaseConfig& cfg, const PlantParams& truth,
                                              double tau);

  L1Law(const CaseConfig& cfg, const LoopCore& core);
  void Initial(double* xc) const { InitialAdaptive(xc, order_); }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Evaluate(const LoopCore& core, const double* x, double r,
                                              LoopSignals* s) const {
    EvaluateAdaptive<O, kTied>(core, x, r, s);
    s->u_cmd = x[AdaptiveLayout::For<O>(core).end];
  }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Derivatives(const LoopCore& core, const double* x, double r,
                                                 LoopSignals* s, double* dx) const {
    AdaptiveDerivatives<O, kForm, kTied>(core, p_.adapt, 1.0, x, r, s, dx);
    const int ul1 = AdaptiveLayout::For<O>(core).end;
    const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
    dx[ul1] = -p_.k * (s->lambda_hat * x[ul1] - (s->u_bl + s->theta.dot(y_star)));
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
    V minus_k;
    int order;
    explicit Lanes(const L1Law* const* c) : order(c[0]->order_) {
      const AdaptiveParams* p[B];
      for (int j = 0; j < B; ++j) {
        p[j] = &c[j]->p_.adapt;
        minus_k[j] = -c[j]->p_.k;
      }
      adapt = AdaptiveLanes<B>::Gather(p);
    }
    void Initial(V* xc) const { xc[order + 6] = lanes::Splat<B>(1.0); }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Evaluate(const CoreLanes<B>& core, const V* x, V r,
                                         SignalLanes<B>* s) const {
      EvaluateAdaptiveLanes<O, kTied>(core, x, r, s);
      s->u_cmd = x[AdaptiveLanesLayout<O>::end];
    }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Derivatives(const CoreLanes<B>& core, const V* x, V r,
                                            SignalLanes<B>* s, V* dx) const {
      AdaptiveDerivativesLanes<O, kForm, kTied>(core, adapt, lanes::Splat<B>(1.0), x, r, s, dx);
      constexpr int ul1 = AdaptiveLanesLayout<O>::end;
      const V dot = (s->theta[0] * s->nz + s->theta[1] * s->q) + s->theta[2] * s->eI;
      dx[ul1] = minus_k * (s->lambda_hat * x[ul1] - (s->u_bl + dot));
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

using L1 = L1Law<ReferenceForm::kHedged>;

}  // namespace adaptune::controllers
