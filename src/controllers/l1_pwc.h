#pragma once
// L1 adaptive control with piecewise-constant adaptation (Hovakimyan and Cao, "L1 Adaptive
// Control Theory", SIAM 2010): a state predictor with a Hurwitz error matrix A_s = -a_s I, an
// estimate of the lumped uncertainty that is recomputed from the prediction error once per
// sampling period and held in between, and the same low-pass filter as L1 (l1.h) between the
// compensated command and the input channel. Config section `l1_pwc`.
//
// Everything is written in the output coordinates y* = [nz, q, eI] of the reference model
// (docs/model.md section 5: A_M, b_M, b; the baseline gains ky, kr). In these coordinates the
// nominal aircraft obeys
//   y*' = A_M y* + b_M r + b (eta - u_BL) + sigma,
// where sigma lumps whatever the nominal model misses (pitch break, lambda, eta_bias, the nz
// feedthrough of eta). The controller's states, at offset c = 3 + O (O = channel order), are
//   [modelled channel (O), yhat (3), u_L1 (1), sigma_hat (3)],  all 0 at trim,
// and it runs:
//   eta_hat     = output of the modelled channel, driven by u_cmd (as the other adaptive laws);
//   yhat'       = A_M y* + b_M r + b (eta_hat - u_BL) + sigma_hat - a_s (yhat - y*),
//                 so the prediction error ytilde = yhat - y* obeys
//                 ytilde' = -a_s ytilde + sigma_hat - sigma;
//   sigma_m     = b' sigma_hat / (b' b)            the part of the estimate u can cancel;
//   u_c         = u_BL - sigma_m;
//   u_L1'       = -k (u_L1 - u_c),  u_cmd = u_L1   (first-order filter, bandwidth k rad/s);
//   sigma_hat'  = 0 between samples. At every sampling instant t_i = i T:
//   sigma_hat   = -Phi(T)^-1 e^{A_s T} ytilde(t_i),   Phi(T) = A_s^-1 (e^{A_s T} - I),
//               = -(a_s / (e^{a_s T} - 1)) ytilde(t_i)    for A_s = -a_s I.
// The update is the estimate that, held over the next period, would bring ytilde back to zero
// at its end if sigma stayed constant. For a constant sigma it settles after one period at
// sigma_hat = e^{-a_s T} sigma (it lags one period), so the matched estimate of a constant input
// disturbance d (sigma = b d) is e^{-a_s T} d; the error bound of the theory shrinks with T.
// sigma also carries the derivative of nz's direct feedthrough of the elevator, which y* as a
// state does not model; while eta moves, that part enters the matched estimate too (the test
// measures what this does to the estimate of a constant bias).
//
// Sampling: T is a whole number of integration steps, M = max(1, round(Ts / sim.dt)), fixed
// when the loop is built; the effective period is T = M sim.dt (Ts = 0.0025 s at dt = 1 ms runs
// at 3 ms). The update runs in AfterStep after every M-th step, on the state at the end of that
// step; the kernel is run with the case's sim.dt (SimOptions from OptionsFor), which this relies
// on. Between samples AfterStep returns at once.
//
// Signals: nz_m, q_m = yhat[0], yhat[1]; theta = sigma_hat (so the recorded theta_nz, theta_q,
// theta_eI columns are the estimate's three components, in g/s, rad/s^2 and g); lambda_hat = 1
// (not estimated); u_c as above.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "adaptune/src/controllers/controller.h"

namespace adaptune::controllers {

/// Section `l1_pwc`: the requested sampling period, the predictor's error pole and the filter
/// bandwidth.
struct L1PwcParams {
  double Ts = 0.01;   // s, > 0 (the effective period is a whole number of sim.dt)
  double a_s = 10.0;  // 1/s, > 0: A_s = -a_s I
  double k = 20.0;    // rad/s, > 0
};

struct L1Pwc {
  static constexpr const char* kName = "l1_pwc";
  static constexpr const char* kDescription = "L1 with piecewise-constant adaptation";
  static constexpr const char* kSection = "l1_pwc";
  static constexpr bool kAdaptive = true;
  using Params = L1PwcParams;
  /// `Ts`, `a_s`, `k`, each > 0. @throws ConfigError naming the field.
  static Params Read(JsonReader r);
  static Json ToJson(const Params& p);
  static std::vector<GeneDefault> Genes() {
    return {{"Ts", "l1_pwc.Ts", 1e-3, 0.1, true}, {"k", "l1_pwc.k", 1.0, 300.0, true}};
  }
  static double* Gain(Params* p, const std::string& path) {
    if (path == "l1_pwc.Ts") return &p->Ts;
    if (path == "l1_pwc.k") return &p->k;
    return nullptr;
  }
  /// The modelled channel, yhat (3), u_L1 and sigma_hat (3).
  static constexpr int States(int order) { return order + 7; }
  static constexpr int ModelStates(int order) { return order; }

  L1Pwc(const CaseConfig& cfg, const LoopCore& core);
  void Initial(double*) const {}  // every state 0 at trim (the kernel zeroes the vector)

  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Evaluate(const LoopCore& core, const double* x, double,
                                              LoopSignals* s) const {
    const Layout L = Layout::For<O>(core);
    const double* sh = x + L.sigma;
    s->theta = Eigen::Vector3d(sh[0], sh[1], sh[2]);
    s->lambda_hat = 1.0;
    s->eta_hat = core.ModelOutput<O, kTied>(x, L.model, s);
    s->nz_m = x[L.yhat];
    s->q_m = x[L.yhat + 1];
    const double sigma_m = (b_unit_[0] * sh[0] + b_unit_[1] * sh[1]) + b_unit_[2] * sh[2];
    s->u_c = s->u_bl - sigma_m;
    s->u_cmd = x[L.u_l1];
  }
  template <int O, bool kTied>
  [[gnu::always_inline]] inline void Derivatives(const LoopCore& core, const double* x, double r,
                                                 LoopSignals* s, double* dx) const {
    const Layout L = Layout::For<O>(core);
    core.ModelDerivatives<O, kTied>(x, L.model, s->u_cmd, dx);
    const ReferenceModel& ref = core.ref;
    const Eigen::Vector3d y_star(s->nz, s->q, s->eI);
    const Eigen::Vector3d y_hat(x[L.yhat], x[L.yhat + 1], x[L.yhat + 2]);
    const Eigen::Vector3d dy = ref.A_M * y_star + ref.b_M * r + ref.b * (s->eta_hat - s->u_bl) +
                               s->theta - p_.a_s * (y_hat - y_star);
    for (int i = 0; i < 3; ++i) dx[L.yhat + i] = dy[i];
    dx[L.u_l1] = -p_.k * (x[L.u_l1] - s->u_c);
    for (int i = 0; i < 3; ++i) dx[L.sigma + i] = 0.0;
  }
  /// At every M-th step: sigma_hat = -gain ytilde from the state at the end of the step.
  template <int O>
  [[gnu::always_inline]] inline void AfterStep(const LoopCore& core, double* x, int step,
                                               double) const {
    if (step % M_ != 0) return;
    const Layout L = Layout::For<O>(core);
    const double nz = core.plant.LoadFactor(x[0], core.channel.Output<O>(x + 3));
    const double y_star[3] = {nz, x[1], x[2]};
    for (int i = 0; i < 3; ++i) x[L.sigma + i] = -gain_ * (x[L.yhat + i] - y_star[i]);
  }

  /// The same for B lanes, each with its own Ts (M), a_s and k (src/lanes.h); the sampled update
  /// is a per-lane select of step % M == 0.
  template <int B>
  struct Lanes {
    using V = lanes::Vec<B>;
    using Mk = lanes::Mask<B>;
    V a_s, minus_k, minus_gain, b_unit[3];
    int M[B];
    explicit Lanes(const L1Pwc* const* c) {
      for (int j = 0; j < B; ++j) {
        a_s[j] = c[j]->p_.a_s;
        minus_k[j] = -c[j]->p_.k;
        minus_gain[j] = -c[j]->gain_;
        for (int i = 0; i < 3; ++i) b_unit[i][j] = c[j]->b_unit_[i];
        M[j] = c[j]->M_;
      }
    }
    void Initial(V*) const {}
    template <int O>
    struct L {
      static constexpr int model = 3 + O, yhat = model + O, u_l1 = yhat + 3, sigma = u_l1 + 1;
    };
    template <int O, bool kTied>
    [[gnu::always_inline]] void Evaluate(const CoreLanes<B>& core, const V* x, V,
                                         SignalLanes<B>* s) const {
      const V* sh = x + L<O>::sigma;
      for (int i = 0; i < 3; ++i) s->theta[i] = sh[i];
      s->lambda_hat = lanes::Splat<B>(1.0);
      s->eta_hat = core.template ModelOutput<O, kTied>(x, L<O>::model, s);
      s->nz_m = x[L<O>::yhat];
      s->q_m = x[L<O>::yhat + 1];
      const V sigma_m = (b_unit[0] * sh[0] + b_unit[1] * sh[1]) + b_unit[2] * sh[2];
      s->u_c = s->u_bl - sigma_m;
      s->u_cmd = x[L<O>::u_l1];
    }
    template <int O, bool kTied>
    [[gnu::always_inline]] void Derivatives(const CoreLanes<B>& core, const V* x, V r,
                                            SignalLanes<B>* s, V* dx) const {
      core.template ModelDerivatives<O, kTied>(x, L<O>::model, s->u_cmd, dx);
      const V y_star[3] = {s->nz, s->q, s->eI};
      const V* y_hat = x + L<O>::yhat;
      const V c = s->eta_hat - s->u_bl;
      for (int i = 0; i < 3; ++i)
        dx[L<O>::yhat + i] =
            (((core.RefProduct(i, y_star) + core.b_M[i] * r) + core.b[i] * c) + s->theta[i]) -
            a_s * (y_hat[i] - y_star[i]);
      dx[L<O>::u_l1] = minus_k * (x[L<O>::u_l1] - s->u_c);
      for (int i = 0; i < 3; ++i) dx[L<O>::sigma + i] = lanes::Splat<B>(0.0);
    }
    template <int O>
    [[gnu::always_inline]] void AfterStep(const CoreLanes<B>& core, V* x, int step, double) const {
      Mk update;
      bool any = false;
      for (int j = 0; j < B; ++j) {
        const bool u = step % M[j] == 0;
        update[j] = u ? -1 : 0;
        any |= u;
      }
      if (!any) return;
      const V nz = core.LoadFactor(x[0], core.template ChannelOutput<O>(x + 3));
      const V y_star[3] = {nz, x[1], x[2]};
      for (int i = 0; i < 3; ++i)
        x[L<O>::sigma + i] = lanes::Select<B>(update, minus_gain * (x[L<O>::yhat + i] - y_star[i]),
                                              x[L<O>::sigma + i]);
    }
  };

 private:
  /// Offsets of the blocks for channel order O (O = 0: the loop's order at run time).
  struct Layout {
    int model, yhat, u_l1, sigma;
    template <int O>
    static Layout For(const LoopCore& core) {
      const int c = core.ControllerOffset<O>();
      const int order = O > 0 ? O : core.channel.order();
      return {c, c + order, c + order + 3, c + order + 4};
    }
  };

  Params p_;
  int M_;             // integration steps per sampling period (>= 1)
  double T_;          // s, the effective period M sim.dt
  double gain_;       // a_s / (e^{a_s T} - 1) = Phi(T)^-1 e^{A_s T} for A_s = -a_s I
  double b_unit_[3];  // b / (b' b): sigma_m = b_unit' sigma_hat
};

}  // namespace adaptune::controllers
