#pragma once
// The controller concept: what one controller of the closed loop declares, and the part of the
// loop every controller shares (LoopCore). A controller is one file pair under src/controllers/
// plus one line in src/controllers/registry.cc; the closed loop, the RK4 kernel, the tuner,
// the maps, the frequency responses, reproduce and the report iterate over the registry.
#include <Eigen/Core>
#include <any>
#include <concepts>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "adaptune/src/baseline.h"
#include "adaptune/src/config.h"
#include "adaptune/src/input_channel.h"
#include "adaptune/src/lanes.h"
#include "adaptune/src/plant.h"
#include "adaptune/src/reference_model.h"

namespace adaptune {

/// Every signal of one evaluation of the loop.
struct LoopSignals {
  double nz = 0, q = 0, alpha = 0, eI = 0;
  double eta = 0, eta_rate = 0, eta_hat = 0;
  double u_bl = 0, u_c = 0, u_cmd = 0;
  double nz_m = 0, q_m = 0;  // reference model / predictor outputs
  double lambda_hat = 1.0;
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();
};

/// What every closed loop has whatever its controller: the true plant, the real input channel
/// (with the unmodelled pure delay tau), the baseline controller and its integrator, and the
/// nominal design every adaptive law uses: the reference model (A_M, b, b_M, P) and a copy of
/// the modelled input channel. The stacked state starts [alpha, q, eI, real channel]; the
/// controller's own states follow at offset 3 + channel order.
struct LoopCore {
  LoopCore(const CaseConfig& cfg, const PlantParams& truth, double tau);
  ShortPeriodPlant plant;
  BaselineController baseline;
  InputChannel channel;  // the real channel; the controllers' model of it is the same chain
  ReferenceModel ref;
  Projection projection;
  double tau;

  /// Offset of the controller's states for channel order O (O = 0: this loop's order).
  template <int O>
  int ControllerOffset() const {
    if constexpr (O > 0)
      return 3 + O;
    else
      return 3 + channel.order();
  }

  /// alpha, q, eI, eta, nz and u_BL at state x and command r. Sums are ordered so that the
  /// terms known from the state alone come first and the one that depends on this stage's nz
  /// last: x -> eta -> nz -> u_cmd -> channel derivative bounds the speed of a step.
  template <int O>
  [[gnu::always_inline]] inline void Evaluate(const double* x, double r, LoopSignals* s) const {
    s->alpha = x[0];
    s->q = x[1];
    s->eI = x[2];
    s->eta = channel.Output<O>(x + 3);
    s->nz = plant.LoadFactor(s->alpha, s->eta);
    const Eigen::Vector3d& ky = baseline.ky();
    const double kr_r = baseline.kr() * r;
    s->u_bl = (ky[1] * s->q + ky[2] * s->eI + kr_r) + ky[0] * s->nz;
  }
  /// eta_hat, the output of the controllers' model of the channel (states at offset `model`).
  /// kTied: the model and the real channel are driven by the same u_cmd (no pure delay) from the
  /// same trim state through the same chain, so their states agree bit for bit; the real
  /// channel's eta is used instead of evaluating the model again. (When a true channel can differ
  /// from the modelled one, the loop must not tie them: see Loop::Run.)
  template <int O, bool kTied>
  [[gnu::always_inline]] inline double ModelOutput(const double* x, int model,
                                                   const LoopSignals* s) const {
    if constexpr (kTied) {
      return s->eta;
    } else {
      return channel.Output<O>(x + model);
    }
  }
  /// Derivatives of the model of the channel, driven by u_cmd; kTied: none, for a tied kernel
  /// does not integrate the model's states (the C::ModelStates(O) at `model`, src/loop_kernel.h):
  /// they are the real channel's.
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void ModelDerivatives(const double* x, int model, double u_cmd,
                                                      double* dx) const {
    if constexpr (!kTied) channel.Derivatives<O>(x + model, u_cmd, dx + model);
  }
  /// Derivatives of [alpha, q, eI, real channel]; `u_real` is the real channel's input (u_cmd,
  /// or the delayed record when tau > 0). Fills s->eta_rate.
  template <int O>
  [[gnu::always_inline]] inline void Derivatives(const double* x, double r, double u_real,
                                                 LoopSignals* s, double* dx) const {
    s->eta_rate = channel.Derivatives<O>(x + 3, u_real, dx + 3);
    dx[0] = plant.AlphaRate(x[0], x[1], s->eta);
    dx[1] = plant.PitchRate(x[0], x[1], s->eta);
    dx[2] = BaselineController::IntegratorDerivative(r, s->nz);
  }
};

/// A tunable gain as a controller declares it: its name, the config path it sets, and the
/// default bounds and scale of the search (the config's `tuner.genes.<controller>` overrides).
struct GeneDefault {
  std::string name;
  std::string path;
  double lower = 0.0, upper = 0.0;
  bool log = true;
};

/// A controller C of the registry provides (checked by the concept below):
///  - `kName` (the CLI and config name), `kDescription`, `kAdaptive` (has adaptive states that
///    the report plots), `kSection` (its config section, "" for none);
///  - `Params`, read by `static Params Read(JsonReader)` (validates, names the field) and
///    written by `static Json ToJson(const Params&)`;
///  - `static std::vector<GeneDefault> Genes()` and `static double* Gain(Params*, path)`: its
///    tunable gains (empty: not tunable);
///  - `C(const CaseConfig&, const LoopCore&)`, `static int States(int channel_order)`,
///    `void Initial(double* xc) const` (its states at trim), and three templates on the
///    channel order O, each with the full stacked state x:
///      `Evaluate<O, kTied>(core, x, r, s)`: u_c, u_cmd and the controller's signals;
///      `Derivatives<O, kTied>(core, x, r, s, dx)`: its states' derivatives;
///      `AfterStep<O>(core, x, step, dt)`: after each RK4 step (projection, sampled updates);
///    a controller with a model of the channel reads and drives it through
///    `core.ModelOutput<O, kTied>` and `core.ModelDerivatives<O, kTied>`, and holds its states
///    first in its block: `static constexpr int ModelStates(int order)` of them (the order, or 0:
///    no model), which a tied kernel does not integrate (the kernels static_assert it).
template <class C>
concept LoopController = requires(const C c, const LoopCore& core, double* x, const double* cx,
                                  LoopSignals* s, typename C::Params* p, JsonReader r) {
  { C::kName } -> std::convertible_to<std::string_view>;
  { C::kDescription } -> std::convertible_to<std::string_view>;
  { C::kSection } -> std::convertible_to<std::string_view>;
  { C::kAdaptive } -> std::convertible_to<bool>;
  { C::Read(r) } -> std::same_as<typename C::Params>;
  { C::ToJson(*p) } -> std::same_as<Json>;
  { C::Genes() } -> std::same_as<std::vector<GeneDefault>>;
  { C::Gain(p, std::string()) } -> std::same_as<double*>;
  { C::States(5) } -> std::same_as<int>;
  { C::ModelStates(5) } -> std::same_as<int>;
  c.Initial(x);
  c.template Evaluate<5, false>(core, cx, 0.0, s);
  c.template Derivatives<5, false>(core, cx, 0.0, s, x);
  c.template Evaluate<5, true>(core, cx, 0.0, s);
  c.template Derivatives<5, true>(core, cx, 0.0, s, x);
  c.template AfterStep<5>(core, x, 1, 1e-3);
};

}  // namespace adaptune
