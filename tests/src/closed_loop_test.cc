// The simulation core against docs/model.md: the desired loop's step (section 3), the paper's three
// equivalence claims (section 8), adaptation, projection and divergence.
#include "adaptune/src/closed_loop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "adaptune/evaluators/step_metrics.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

SimulationResult RunLoop(const CaseConfig& cfg, ControllerKind kind, const CommandSpec& cmd,
                         double horizon) {
  return Simulate(ClosedLoop(cfg, kind), cfg, cmd, horizon, Record::kAll);
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0.0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

double MaxAbs(const std::vector<double>& a) {
  double m = 0.0;
  for (double v : a) m = std::max(m, std::abs(v));
  return m;
}

TEST(DesiredLoop, OneGStepMatchesModelSection3) {
  const CaseConfig cfg = PaperCase();
  const SimulationResult run = RunLoop(cfg, ControllerKind::kDesired, StepCommand(1.0, 1.0), 31.0);
  ASSERT_TRUE(run.ok()) << run.Brief();
  const StepMetrics m = ComputeStepMetrics(run.traj.t, run.traj.nz, 1.0, 1.0);
  EXPECT_NEAR(m.overshoot, 0.0458, 0.01 * 0.0458);
  EXPECT_NEAR(m.rise80_s, 3.286, 0.01 * 3.286);
  EXPECT_NEAR(m.settle5_s, 3.876, 0.01 * 3.876);
  EXPECT_NEAR(m.settle1_s, 9.362, 0.01 * 9.362);
  EXPECT_EQ(HandlingQualityLevel(m, cfg.levels), 1);
}

TEST(BaselineLoop, PitchBreakOvershootsAbout47PercentAndDoesNotSettle) {
  const CaseConfig cfg = PaperCase();
  ASSERT_TRUE(cfg.plant.pitch_break);
  const SimulationResult run = RunLoop(cfg, ControllerKind::kBaseline, StepCommand(1.0, 1.0), 25.0);
  ASSERT_TRUE(run.ok());
  const StepMetrics m = ComputeStepMetrics(run.traj.t, run.traj.nz, 1.0, 1.0);
  EXPECT_NEAR(m.overshoot, 0.47, 0.02);
  EXPECT_FALSE(m.settled5());
}

TEST(BaselineLoop, WithoutPitchBreakEqualsDesiredLoop) {
  CaseConfig cfg = PaperCase();
  cfg.plant.pitch_break = false;
  const auto a = RunLoop(cfg, ControllerKind::kBaseline, cfg.command, 25.0);
  const auto b = RunLoop(cfg, ControllerKind::kDesired, cfg.command, 25.0);
  EXPECT_EQ(MaxAbsDiff(a.traj.nz, b.traj.nz), 0.0);
}

// Section 8.1: the L1 predictor written literally (eq. 22) and the hedged reference model
// (eq. 21) integrated on the same signals give the same trajectories to round-off.
TEST(Equivalence, PredictorFormEqualsHedgedReferenceForm) {
  CaseConfig cfg = PaperCase();
  testing::L1Of(cfg).adapt.gamma = Eigen::Vector3d(2e-6, 1e-6, 1e-6);  // adaptation clearly active
  testing::L1Of(cfg).adapt.gamma_lambda = 0.5;
  testing::L1Of(cfg).form = PredictorForm::kHedged;
  const auto hedged = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  testing::L1Of(cfg).form = PredictorForm::kPredictor;
  const auto predictor = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  ASSERT_TRUE(hedged.ok() && predictor.ok());
  EXPECT_GT(MaxAbs(hedged.traj.theta_nz), 1e-5);  // the check is not vacuous
  EXPECT_LT(MaxAbsDiff(hedged.traj.nz, predictor.traj.nz), 1e-10);
  EXPECT_LT(MaxAbsDiff(hedged.traj.nz_m, predictor.traj.nz_m), 1e-10);
  EXPECT_LT(MaxAbsDiff(hedged.traj.theta_eI, predictor.traj.theta_eI), 1e-13);
  EXPECT_LT(MaxAbsDiff(hedged.traj.lambda_hat, predictor.traj.lambda_hat), 1e-12);
}

CaseConfig MracBehindFilter(CaseConfig cfg, double k) {
  testing::MracOf(cfg) = testing::L1Of(cfg).adapt;
  cfg.input.structural_filter = TransferFunction{{k}, {1.0, k}};  // k/(s+k) in front of both
  return cfg;
}

// Section 8.2: with known control effectiveness (gamma_lambda = 0, lambda_hat = 1), L1 with gain k
// equals MRAC with hedging whose real and modelled input channel are preceded by k/(s+k).
TEST(Equivalence, KnownEffectivenessL1EqualsMracBehindFixedFilter) {
  CaseConfig cfg = PaperCase();
  testing::L1Of(cfg).adapt.gamma = Eigen::Vector3d(2e-6, 1e-6, 1e-6);
  testing::L1Of(cfg).adapt.gamma_lambda = 0.0;
  const auto l1 = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  const auto mrac = RunLoop(MracBehindFilter(cfg, testing::L1Of(cfg).k), ControllerKind::kMrac,
                            cfg.command, 25.0);
  ASSERT_TRUE(l1.ok() && mrac.ok());
  EXPECT_GT(MaxAbs(l1.traj.theta_nz), 1e-5);
  EXPECT_EQ(MaxAbs(l1.traj.lambda_hat), 1.0);
  EXPECT_LT(MaxAbsDiff(l1.traj.nz, mrac.traj.nz), 1e-9);
  EXPECT_LT(MaxAbsDiff(l1.traj.q, mrac.traj.q), 1e-11);
  EXPECT_LT(MaxAbsDiff(l1.traj.eta, mrac.traj.eta), 1e-11);
  EXPECT_LT(MaxAbsDiff(l1.traj.nz_m, mrac.traj.nz_m), 1e-9);
  EXPECT_LT(MaxAbsDiff(l1.traj.theta_nz, mrac.traj.theta_nz), 1e-12);
  // The L1 command is the filtered u_c; MRAC's u_cmd is u_c itself, filtered in the channel.
  EXPECT_LT(MaxAbsDiff(l1.traj.u_c, mrac.traj.u_c), 1e-11);
}

// Section 8.3: with unknown control effectiveness the two differ, and the L1 filter's
// bandwidth is lambda_hat k, moving with the estimate.
TEST(Equivalence, UnknownEffectivenessDiffersAndBandwidthIsLambdaHatK) {
  CaseConfig cfg = PaperCase();
  cfg.plant.lambda = 0.5;
  testing::L1Of(cfg).adapt.gamma = Eigen::Vector3d(2e-6, 1e-6, 1e-6);
  testing::L1Of(cfg).adapt.gamma_lambda = 50.0;
  const auto l1 = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  const auto mrac = RunLoop(MracBehindFilter(cfg, testing::L1Of(cfg).k), ControllerKind::kMrac,
                            cfg.command, 25.0);
  ASSERT_TRUE(l1.ok() && mrac.ok());
  const auto [lo, hi] = std::minmax_element(l1.traj.lambda_hat.begin(), l1.traj.lambda_hat.end());
  ASSERT_GT(*hi - *lo, 0.05) << "lambda_hat must move for this check to mean anything";
  EXPECT_GT(MaxAbsDiff(l1.traj.nz, mrac.traj.nz), 1e-4);

  // u_L1' = -k lambda_hat (u_L1 - u_c): the instantaneous pole of the filter is lambda_hat k.
  // Central differences of the sampled u_L1 against the right-hand side at the same sample.
  const auto& u = l1.traj.u_cmd;
  const double dt = cfg.sim.dt;
  const double scale = MaxAbs(u);
  int checked = 0;
  for (size_t i = 1; i + 1 < u.size(); ++i) {
    const double gap = u[i] - l1.traj.u_c[i];
    if (std::abs(gap) < 0.05 * scale) continue;
    const double bandwidth = -(u[i + 1] - u[i - 1]) / (2.0 * dt) / gap;
    EXPECT_NEAR(bandwidth, l1.traj.lambda_hat[i] * testing::L1Of(cfg).k,
                2e-3 * testing::L1Of(cfg).k)
        << "t = " << i * dt;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(Adaptation, MovesWithPitchBreakAndStaysWhenNothingExcitesIt) {
  const CaseConfig cfg = PaperCase();
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    const auto excited = RunLoop(cfg, kind, cfg.command, 25.0);
    ASSERT_TRUE(excited.ok());
    EXPECT_GT(MaxAbs(excited.traj.theta_nz), 1e-5) << Name(kind);
    EXPECT_GT(MaxAbs(excited.traj.theta_eI), 1e-5) << Name(kind);
    EXPECT_GT(std::abs(excited.traj.lambda_hat.back() - 1.0), 1e-5) << Name(kind);

    const auto quiet = RunLoop(cfg, kind, StepCommand(1.0, 0.0), 25.0);
    ASSERT_TRUE(quiet.ok());
    EXPECT_EQ(MaxAbs(quiet.traj.theta_nz), 0.0);
    EXPECT_EQ(MaxAbs(quiet.traj.theta_q), 0.0);
    EXPECT_EQ(MaxAbs(quiet.traj.theta_eI), 0.0);
    EXPECT_EQ(MaxAbs(quiet.traj.lambda_hat), 1.0);
    EXPECT_EQ(MaxAbs(quiet.traj.nz), 0.0);
  }
}

TEST(Projection, KeepsEveryParameterInItsSet) {
  CaseConfig cfg = PaperCase();
  cfg.projection.theta_max = Eigen::Vector3d(5e-5, 5e-6, 1e-4);
  cfg.projection.lambda_min = 0.9;
  cfg.projection.lambda_max = 1.1;
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    AdaptiveParams& a =
        kind == ControllerKind::kMrac ? testing::MracOf(cfg) : testing::L1Of(cfg).adapt;
    a.gamma = Eigen::Vector3d(3e-6, 3e-6, 3e-6);
    a.gamma_lambda = 200.0;
    const auto run = RunLoop(cfg, kind, cfg.command, 25.0);
    const auto& t = run.traj;
    bool hit_theta = false, hit_lambda = false;
    for (size_t i = 0; i < t.size(); ++i) {
      ASSERT_LE(std::abs(t.theta_nz[i]), 5e-5);
      ASSERT_LE(std::abs(t.theta_q[i]), 5e-6);
      ASSERT_LE(std::abs(t.theta_eI[i]), 1e-4);
      ASSERT_GE(t.lambda_hat[i], 0.9);
      ASSERT_LE(t.lambda_hat[i], 1.1);
      hit_theta |= std::abs(t.theta_eI[i]) == 1e-4 || std::abs(t.theta_nz[i]) == 5e-5 ||
                   std::abs(t.theta_q[i]) == 5e-6;
      hit_lambda |= t.lambda_hat[i] == 0.9 || t.lambda_hat[i] == 1.1;
    }
    EXPECT_TRUE(hit_theta) << Name(kind) << ": the bounds were never reached, test is vacuous; max "
                           << MaxAbs(t.theta_nz) << " " << MaxAbs(t.theta_q) << " "
                           << MaxAbs(t.theta_eI) << " lambda "
                           << *std::min_element(t.lambda_hat.begin(), t.lambda_hat.end()) << ".."
                           << *std::max_element(t.lambda_hat.begin(), t.lambda_hat.end());
    EXPECT_TRUE(hit_lambda) << Name(kind);
  }
}

TEST(Divergence, AbsurdGainEndsAsDivergedWithoutNaN) {
  CaseConfig cfg = PaperCase();
  testing::MracOf(cfg).gamma = Eigen::Vector3d(1.0, 1.0, 1.0);
  cfg.projection.theta_max = Eigen::Vector3d(1e3, 1e3, 1e3);
  const auto run = RunLoop(cfg, ControllerKind::kMrac, cfg.command, 25.0);
  EXPECT_EQ(run.status, SimStatus::kDiverged);
  EXPECT_LT(run.t_end, 25.0);
  EXPECT_FALSE(run.message.empty());
  for (double v : run.traj.nz) ASSERT_TRUE(std::isfinite(v));
  for (double v : run.traj.u_cmd) ASSERT_TRUE(std::isfinite(v));
  EXPECT_NE(run.Brief().find("diverged"), std::string::npos);
}

TEST(Simulator, SameInputsSameBits) {
  const CaseConfig cfg = PaperCase();
  const auto a = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  const auto b = RunLoop(cfg, ControllerKind::kL1, cfg.command, 25.0);
  EXPECT_EQ(a.traj.nz, b.traj.nz);
  EXPECT_EQ(a.traj.theta_eI, b.traj.theta_eI);
}

TEST(Simulator, SamplesEveryStepInclusive) {
  const CaseConfig cfg = PaperCase();
  const auto run = RunLoop(cfg, ControllerKind::kBaseline, cfg.command, 25.0);
  EXPECT_EQ(run.traj.size(), 25001u);
  EXPECT_DOUBLE_EQ(run.traj.t.back(), 25.0);
  // The step at t = 1 s takes effect at step round(1/dt) = 1000.
  EXPECT_EQ(run.traj.r[999], 0.0);
  EXPECT_EQ(run.traj.r[1000], 1.0);
  EXPECT_EQ(run.traj.r[11000], 0.0);
}

// The simulator has one kernel per channel order 3..7 and a general one for the rest. A
// structural filter whose poles cancel its zeros leaves the channel's transfer function as it
// is but raises its order. From the paper channel (order 5) and the same without the computer
// delay's Pade (order 3), cancelling filters of order 1..3 reach orders 4..8 (8 runs the general
// kernel), and each run must reproduce its base channel's run up to rounding.
TEST(Simulator, EveryKernelOrderGivesTheSameLoop) {
  const CaseConfig paper = PaperCase();
  CaseConfig no_pade = paper;
  no_pade.input.computer_delay = TransferFunction{{1.0}, {1.0}};
  const std::vector<TransferFunction> cancelling = {
      {{1.0, 4.0}, {1.0, 4.0}},                             // (s+4)/(s+4)
      {{1.0, 9.0, 20.0}, {1.0, 9.0, 20.0}},                 // (s+4)(s+5) over the same
      {{1.0, 15.0, 74.0, 120.0}, {1.0, 15.0, 74.0, 120.0}}  // (s+4)(s+5)(s+6) over the same
  };
  std::set<int> orders;
  for (const CaseConfig* base : std::vector<const CaseConfig*>{&paper, &no_pade}) {
    for (ControllerKind kind :
         {ControllerKind::kBaseline, ControllerKind::kMrac, ControllerKind::kL1}) {
      const ClosedLoop base_loop(*base, kind);
      orders.insert(base_loop.channel().order());
      const auto reference = Simulate(base_loop, *base, base->command, 25.0, Record::kAll);
      ASSERT_TRUE(reference.ok());
      for (const TransferFunction& filter : cancelling) {
        CaseConfig cfg = *base;
        cfg.input.structural_filter = filter;
        const ClosedLoop loop(cfg, kind);
        SCOPED_TRACE(std::string(Name(kind)) + ", channel order " +
                     std::to_string(loop.channel().order()));
        ASSERT_EQ(loop.channel().order(), base_loop.channel().order() + filter.order());
        orders.insert(loop.channel().order());
        const auto run = Simulate(loop, cfg, cfg.command, 25.0, Record::kAll);
        ASSERT_TRUE(run.ok());
        // Measured: nz within 4e-15 g (rounding).
        EXPECT_LT(MaxAbsDiff(run.traj.nz, reference.traj.nz), 1e-12);
        EXPECT_LT(MaxAbsDiff(run.traj.eta, reference.traj.eta), 1e-15);
        EXPECT_LT(MaxAbsDiff(run.traj.u_cmd, reference.traj.u_cmd), 1e-14);
        EXPECT_LT(MaxAbsDiff(run.traj.theta_nz, reference.traj.theta_nz), 1e-15);
        EXPECT_LT(MaxAbsDiff(run.traj.lambda_hat, reference.traj.lambda_hat), 1e-12);
      }
    }
  }
  EXPECT_EQ(orders, (std::set<int>{3, 4, 5, 6, 7, 8}));
}

// Without a pure delay the kernel ties the controllers' model of the channel to the real channel
// instead of integrating both: every signal of every registered controller must be the same,
// bit for bit, as with the model integrated on its own, through a step with the pitch break
// (the tuning command) and through a run that diverges mid-way.
TEST(Simulator, TiedModelChannelGivesTheSameBits) {
  for (const bool diverging : {false, true}) {
    CaseConfig cfg = PaperCase();
    if (diverging) {
      testing::MracOf(cfg).gamma = Eigen::Vector3d(1.0, 1.0, 1.0);
      testing::L1Of(cfg).adapt.gamma = Eigen::Vector3d(1.0, 1.0, 1.0);
      cfg.projection.theta_max = Eigen::Vector3d(1e3, 1e3, 1e3);
    }
    for (const ControllerKind kind : AllControllers()) {
      SCOPED_TRACE(std::string(Name(kind)) + (diverging ? ", diverging" : ""));
      const ClosedLoop loop(cfg, kind);
      const std::vector<double> r = cfg.command.Sample(cfg.sim.dt, StepsFor(25.0, cfg.sim.dt));
      SimOptions tied = OptionsFor(cfg, Record::kAll);
      SimOptions separate = tied;
      separate.tie_model_channel = false;
      const SimulationResult a = Simulate(loop, r, tied);
      const SimulationResult b = Simulate(loop, r, separate);
      EXPECT_EQ(a.status, b.status);
      EXPECT_EQ(a.steps, b.steps);
      EXPECT_EQ(a.traj.nz, b.traj.nz);
      EXPECT_EQ(a.traj.u_cmd, b.traj.u_cmd);
      EXPECT_EQ(a.traj.eta_hat, b.traj.eta_hat);
      EXPECT_EQ(a.traj.nz_m, b.traj.nz_m);
      EXPECT_EQ(a.traj.theta_nz, b.traj.theta_nz);
      EXPECT_EQ(a.traj.lambda_hat, b.traj.lambda_hat);
      if (kind == ControllerKind::kMrac) {
        EXPECT_EQ(a.ok(), !diverging);
      }
    }
  }
}

}  // namespace
}  // namespace adaptune
