// Analytic margins of LTI loops: closed-form loops first, then the paper's baseline loop.
#include "adaptune/evaluators/analytic_margins.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "adaptune/src/config.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;
using testing::Tf;

constexpr double kPi = std::numbers::pi;

// L = k/s: one crossover at k, PM 90 deg, delay margin pi/(2k), no phase crossover.
TEST(ComputeMargins, IntegratorKnownAnswer) {
  const LoopMargins m = ComputeMargins(Tf({2.5}, {1.0, 0.0}));
  ASSERT_EQ(m.gain_crossovers.size(), 1u);
  EXPECT_NEAR(m.crossover_rad_s, 2.5, 1e-10);
  EXPECT_NEAR(m.phase_margin_deg, 90.0, 1e-9);
  EXPECT_NEAR(m.time_delay_margin_s, kPi / 5.0, 1e-10);
  EXPECT_TRUE(m.phase_crossovers.empty());
  EXPECT_TRUE(std::isinf(m.gain_margin_db));
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_TRUE(ToJson(m).at("gain_margin_db").is_null());
}

// L = K/(s+1)^3: phase crossover at sqrt(3) where |L| = K/8; gain crossover where
// (1 + w^2)^(3/2) = K; PM = 180 - 3 atan(w_c).
TEST(ComputeMargins, ThirdOrderLagKnownAnswer) {
  const double K = 2.0;
  const LoopMargins m = ComputeMargins(Tf({K}, {1.0, 3.0, 3.0, 1.0}));
  const double wc = std::sqrt(std::pow(K, 2.0 / 3.0) - 1.0);
  const double pm = 180.0 - 3.0 * std::atan(wc) * 180.0 / kPi;
  ASSERT_EQ(m.gain_crossovers.size(), 1u);
  ASSERT_EQ(m.phase_crossovers.size(), 1u);
  EXPECT_NEAR(m.crossover_rad_s, wc, 1e-10);
  EXPECT_NEAR(m.phase_margin_deg, pm, 1e-8);
  EXPECT_NEAR(m.time_delay_margin_s, pm * kPi / 180.0 / wc, 1e-9);
  EXPECT_NEAR(m.phase_crossover_rad_s, std::sqrt(3.0), 1e-10);
  EXPECT_NEAR(m.gain_margin_db, 20.0 * std::log10(8.0 / K), 1e-9);
  EXPECT_TRUE(m.closed_loop_stable);
  EXPECT_TRUE(m.warnings.empty());
}

// L = 1/(s+1)^2: |1 + L(jw)|^2 = (4 + w^4)/(1 + w^2)^2, smallest at w = 2 where it is 0.8.
TEST(ComputeMargins, StabilityMarginKnownAnswer) {
  const LoopMargins m = ComputeMargins(Tf({1.0}, {1.0, 2.0, 1.0}));
  EXPECT_NEAR(m.stability_margin, std::sqrt(0.8), 1e-12);
  EXPECT_NEAR(m.stability_margin_rad_s, 2.0, 1e-6);
}

// Above K = 8 the same loop is unstable: negative gain margin, delay margin 0, and a warning.
TEST(ComputeMargins, UnstableClosedLoopHasZeroDelayMargin) {
  const LoopMargins m = ComputeMargins(Tf({10.0}, {1.0, 3.0, 3.0, 1.0}));
  EXPECT_FALSE(m.closed_loop_stable);
  EXPECT_EQ(m.time_delay_margin_s, 0.0);
  EXPECT_NEAR(m.gain_margin_db, 20.0 * std::log10(8.0 / 10.0), 1e-9);
  EXPECT_LT(m.phase_margin_deg, 0.0);
  ASSERT_FALSE(m.warnings.empty());
  EXPECT_NE(m.warnings.back().find("unstable"), std::string::npos);
}

// A loop with three gain crossovers (a resonance lifts |L| above 1 again near 10 rad/s):
// every crossover is found, checked against a brute-force scan of |L| on a 10^6-point grid,
// and the delay margin is the minimum of PM/omega over all three.
TEST(ComputeMargins, EveryGainCrossoverIsFound) {
  // L = (0.5 s^2 + 0.1 s + 100) / (s (s^2 + 0.2 s + 100)) = (1/s)(0.5 + 50/(s^2 + 0.2 s + 100)).
  const TransferFunction tf{{0.5, 0.1, 100.0}, {1.0, 0.2, 100.0, 0.0}};
  const LoopMargins m = ComputeMargins(ToStateSpace(tf));
  ASSERT_EQ(m.gain_crossovers.size(), 3u);

  std::vector<double> brute;
  const int n = 1000000;
  double prev = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double w = std::pow(10.0, -2.0 + 5.0 * i / n);
    const double lm = std::log(std::abs(tf.At(w)));
    if (i > 0 && (lm > 0.0) != (prev > 0.0)) brute.push_back(w);
    prev = lm;
  }
  ASSERT_EQ(brute.size(), 3u);
  double tdm = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const GainCrossover& c = m.gain_crossovers[k];
    EXPECT_NEAR(c.omega, brute[k], brute[k] * 2e-5);  // one brute-force grid step
    EXPECT_NEAR(std::abs(tf.At(c.omega)), 1.0, 1e-10);
    // Phase margin from the transfer function directly, then the lag in [0, 360).
    double pm = 180.0 + std::arg(tf.At(c.omega)) * 180.0 / kPi;
    pm = std::remainder(pm, 360.0);
    EXPECT_NEAR(c.phase_margin_deg, pm, 1e-8);
    const double lag = pm < 0 ? pm + 360.0 : pm;
    tdm = std::min(tdm, lag * kPi / 180.0 / c.omega);
  }
  // Closed-loop stability from the characteristic polynomial num + den, independently.
  bool stable = true;
  for (const auto& r : PolynomialRoots({1.0, 0.7, 100.1, 100.0})) stable &= r.real() < 0.0;
  EXPECT_EQ(m.closed_loop_stable, stable);
  if (stable) {
    EXPECT_NEAR(m.time_delay_margin_s, tdm, 1e-9);
  }
}

TEST(ComputeMargins, WarnsWhenTheGridEndsAboveUnitGain) {
  MarginOptions o;
  o.omega_max = 1.0;
  const LoopMargins m = ComputeMargins(Tf({10.0}, {1.0, 0.0}), o);  // crossover at 10 > 1
  EXPECT_TRUE(m.gain_crossovers.empty());
  ASSERT_FALSE(m.warnings.empty());
  EXPECT_NE(m.warnings.front().find("omega_max"), std::string::npos);
  o.points_per_decade = 3;
  EXPECT_THROW(ComputeMargins(Tf({1.0}, {1.0, 0.0}), o), std::invalid_argument);
}

// The paper's baseline loop (docs/model.md section 3; Octave's control package and scipy): one gain
// crossover at 0.786 rad/s, PM 53.35 deg, time-delay margin 1.185 s, GM 21.1 dB at 3.18 rad/s.
TEST(AnalyticMargins, BaselineLoopKnownAnswers) {
  const CaseConfig cfg = PaperCase();
  const LoopMargins m = AnalyticMargins(cfg, ControllerKind::kDesired);
  EXPECT_TRUE(m.closed_loop_stable);
  ASSERT_EQ(m.gain_crossovers.size(), 1u);
  EXPECT_NEAR(m.time_delay_margin_s, 1.185, 0.003);
  EXPECT_NEAR(m.phase_margin_deg, 53.35, 0.3);
  EXPECT_NEAR(m.crossover_rad_s, 0.786, 0.0005);
  EXPECT_NEAR(m.gain_margin_db, 21.1, 0.05);
  EXPECT_NEAR(m.phase_crossover_rad_s, 3.18, 0.005);
  EXPECT_TRUE(m.warnings.empty());
  // The refined crossovers are roots to near machine precision when L is evaluated by the
  // plain LU route of StateSpace::At (not the margin search's balanced Hessenberg route).
  const StateSpace L = BrokenLoop(cfg, ControllerKind::kDesired);
  EXPECT_NEAR(std::abs(L.At(m.crossover_rad_s)(0)), 1.0, 1e-12);
  EXPECT_NEAR(std::abs(std::arg(L.At(m.phase_crossover_rad_s)(0))), kPi, 1e-11);
  // Closed-loop poles include the reference model's short-period pair only approximately (the
  // input channel is not in A_M); they must all be in the left half plane.
  for (const auto& p : m.closed_loop_poles) EXPECT_LT(p.real(), 0.0);
  const Json j = ToJson(m);
  for (const char* key :
       {"time_delay_margin_s", "phase_margin_deg", "crossover_rad_s", "gain_margin_db"})
    EXPECT_TRUE(j.at(key).is_number()) << key;
  EXPECT_EQ(j.at("gain_crossovers").size(), 1u);
}

// `baseline` is the case's true plant (no pitch break), `desired` the design plant: on the
// paper case they coincide; with lambda = 2 the loop gain doubles, so the gain margin drops by
// exactly 20 log10 2 at the same phase crossover.
TEST(AnalyticMargins, BaselineFollowsTheTruePlant) {
  const LoopMargins des = AnalyticMargins(PaperCase(), ControllerKind::kDesired);
  const LoopMargins same = AnalyticMargins(PaperCase(), ControllerKind::kBaseline);
  EXPECT_DOUBLE_EQ(same.time_delay_margin_s, des.time_delay_margin_s);
  const CaseConfig cfg = PaperCase({"plant.lambda=2"});
  const LoopMargins two = AnalyticMargins(cfg, ControllerKind::kBaseline);
  EXPECT_NEAR(two.phase_crossover_rad_s, des.phase_crossover_rad_s, 1e-9);
  EXPECT_NEAR(two.gain_margin_db, des.gain_margin_db - 20.0 * std::log10(2.0), 1e-9);
  EXPECT_DOUBLE_EQ(AnalyticMargins(cfg, ControllerKind::kDesired).gain_margin_db,
                   des.gain_margin_db);
  // The pitch break is nonlinear; the analytic loop ignores it whatever the case says.
  EXPECT_TRUE(cfg.plant.pitch_break);
}

TEST(AnalyticMargins, AdaptiveLoopsAreRejectedNamingTheField) {
  const CaseConfig cfg = PaperCase();
  try {
    BrokenLoop(cfg, ControllerKind::kMrac, "--controller");
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "--controller");
    EXPECT_NE(std::string(e.what()).find("not LTI"), std::string::npos) << e.what();
  }
}

// The loop's frequency response agrees with the plant, channel and controller evaluated as
// transfer functions at one frequency (an independent route to L(j omega)).
TEST(AnalyticMargins, BrokenLoopMatchesTheBlockDiagram) {
  const CaseConfig cfg = PaperCase();
  const StateSpace L = BrokenLoop(cfg, ControllerKind::kDesired);
  const auto& c = cfg.design;
  const double vg = cfg.plant.V / cfg.plant.g;
  for (double w : {0.01, 0.786, 3.18, 50.0}) {
    const std::complex<double> s(0.0, w);
    const std::complex<double> channel = cfg.input.structural_filter.Evaluate(s) *
                                         cfg.input.computer_delay.Evaluate(s) *
                                         cfg.input.actuator.Evaluate(s);
    // Short period: [s - Za, -(1+Zq); -Ma, s - Mq] x = [Ze; Me] eta.
    const std::complex<double> det = (s - c.Za) * (s - c.Mq) - (1.0 + c.Zq) * c.Ma;
    const std::complex<double> alpha = ((s - c.Mq) * c.Ze + (1.0 + c.Zq) * c.Me) / det;
    const std::complex<double> q = ((s - c.Za) * c.Me + c.Ma * c.Ze) / det;
    const std::complex<double> nz = -vg * (c.Za * alpha + c.Ze);
    const std::complex<double> eI = -nz / s;
    const Eigen::Vector3d& ky = cfg.baseline.ky;
    const std::complex<double> expected = -(ky[0] * nz + ky[1] * q + ky[2] * eI) * channel;
    const std::complex<double> got = L.At(w)(0);
    EXPECT_NEAR(std::abs(got - expected), 0.0, 1e-10 * std::abs(expected)) << "omega " << w;
  }
}

}  // namespace
}  // namespace adaptune
