// Tracking cost J (docs/model.md section 11).
#include "adaptune/evaluators/tracking_cost.h"

#include <gtest/gtest.h>

#include <cmath>

#include "adaptune/src/config.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

// Without the pitch break the ideal control is the desired control itself, so the desired loop
// scored against itself costs exactly 0 (same arithmetic, bit for bit).
TEST(TrackingCost, DesiredAgainstItselfIsZero) {
  const CaseConfig cfg = PaperCase({"plant.pitch_break=false"});
  const CostTerms c = TuningCost(cfg, ControllerKind::kDesired);
  EXPECT_FALSE(c.diverged);
  EXPECT_EQ(c.linf, 0.0);
  EXPECT_EQ(c.rms, 0.0);
  EXPECT_EQ(c.control, 0.0);
  EXPECT_EQ(c.J, 0.0);
}

// With the pitch break on (the tuning case) the desired loop still tracks itself exactly; only
// the control term remains: the desired control is not the ideal one, by f(alpha_des)/Me.
TEST(TrackingCost, DesiredWithPitchBreakLeavesOnlyTheIdealControlGap) {
  const CaseConfig cfg = PaperCase();
  const std::vector<double> r =
      cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.sim.horizon, cfg.sim.dt));
  const DesiredResponse des = ComputeDesired(cfg, r);
  const CostTerms c = TuningCost(cfg, ControllerKind::kDesired, des);
  EXPECT_EQ(c.linf, 0.0);
  EXPECT_EQ(c.rms, 0.0);
  // By hand from the desired trajectory: f = -2 Ma0 (alpha - alpha_b) above the break.
  const double ab = cfg.plant.alpha_break_deg * M_PI / 180.0;
  double s2 = 0.0, umax = 0.0;
  for (size_t i = 0; i < des.alpha.size(); ++i) {
    const double f =
        des.alpha[i] >= ab ? -2.0 * cfg.plant.pitch_break_Ma0 * (des.alpha[i] - ab) : 0.0;
    const double du = f / cfg.design.Me;  // u_des - u_ideal
    s2 += du * du;
    umax = std::max(umax, std::abs(des.u[i] - du));
  }
  EXPECT_GT(s2, 0.0);  // the 1 g command does cross the 1.5 deg break
  EXPECT_NEAR(c.control, std::sqrt(s2 / des.alpha.size()) / umax, 1e-12);
  EXPECT_DOUBLE_EQ(c.J, c.control);
}

// J's three terms recomputed by hand on a four-sample signal, with unequal weights.
TEST(TrackingCost, TermsByHandOnASmallSignal) {
  SimulationResult run;
  run.dt = 0.5;
  run.t_end = 1.5;
  run.traj.nz = {0.0, 1.0, 2.0, 1.0};
  run.traj.u_cmd = {0.0, 0.1, 0.2, 0.3};
  DesiredResponse des;
  des.nz = {0.0, 0.5, 1.5, 1.5};
  des.u_ideal = {0.0, 0.2, 0.2, -0.1};
  des.max_abs_u_ideal = 0.2;
  CostParams w;
  w.w_inf = 2.0;
  w.w_2 = 3.0;
  w.w_u = 0.5;
  const CostTerms c = TrackingCost(run, des, w);
  // e = [0, 0.5, 0.5, -0.5]: max|e| = 0.5, rms(e) = sqrt(0.75 / 4).
  // u - u_ideal = [0, -0.1, 0, 0.4]: rms = sqrt(0.17 / 4), divided by max|u_ideal| = 0.2.
  EXPECT_NEAR(c.linf, 2.0 * 0.5, 1e-15);
  EXPECT_NEAR(c.rms, 3.0 * std::sqrt(0.75 / 4.0), 1e-15);
  EXPECT_NEAR(c.control, 0.5 * std::sqrt(0.17 / 4.0) / 0.2, 1e-15);
  EXPECT_NEAR(c.J, c.linf + c.rms + c.control, 1e-15);
  EXPECT_FALSE(c.diverged);
  const Json j = ToJson(c);
  EXPECT_DOUBLE_EQ(j.at("J").get<double>(), c.J);
  EXPECT_DOUBLE_EQ(j.at("terms").at("linf").get<double>(), c.linf);
  EXPECT_DOUBLE_EQ(j.at("terms").at("rms").get<double>(), c.rms);
  EXPECT_DOUBLE_EQ(j.at("terms").at("control").get<double>(), c.control);
}

// A diverged run costs more than any finite run and less the longer it survived.
TEST(TrackingCost, DivergedPenaltyIsFiniteLargerAndGraded) {
  DesiredResponse des;
  des.nz.assign(11, 0.0);  // T = 10 dt = 1 s
  des.u_ideal.assign(11, 0.1);
  des.max_abs_u_ideal = 0.1;
  CostParams w;
  auto diverged_at = [&](int samples) {
    SimulationResult run;
    run.status = SimStatus::kDiverged;
    run.dt = 0.1;
    run.t_end = (samples - 1) * 0.1;
    run.traj.nz.assign(samples, 40.0);
    run.traj.u_cmd.assign(samples, 1.0);
    return TrackingCost(run, des, w);
  };
  const CostTerms early = diverged_at(2), late = diverged_at(10);
  EXPECT_TRUE(early.diverged);
  EXPECT_TRUE(std::isfinite(early.J));
  EXPECT_GT(early.J, late.J);
  EXPECT_GT(late.J, w.diverged_penalty);
  EXPECT_NEAR(early.J, w.diverged_penalty * (2.0 - 0.1), 1e-6);
  EXPECT_NEAR(late.J, w.diverged_penalty * (2.0 - 0.9), 1e-6);
  // Terms of the part that exists are still reported.
  EXPECT_DOUBLE_EQ(late.linf, 40.0);
}

TEST(TrackingCost, MismatchedSamplesThrow) {
  SimulationResult run;
  run.traj.nz = {0.0, 1.0, 2.0};
  run.traj.u_cmd = {0.0, 1.0};
  DesiredResponse des;
  des.nz = {0.0, 0.0, 0.0};
  des.u_ideal = {0.0, 0.0, 0.0};
  try {
    TrackingCost(run, des, CostParams{});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("samples"), std::string::npos) << e.what();
  }
}

// docs/model.md section 11: on the reference the baseline with the pitch break scores about
// 0.45 + 0.18 + 0.19; section 13: MRAC at Gamma = 1e-6 tracks far better than the baseline.
TEST(TrackingCost, BaselineAndMracOnThePaperCase) {
  const CaseConfig cfg = PaperCase();
  const std::vector<double> r =
      cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.sim.horizon, cfg.sim.dt));
  const DesiredResponse des = ComputeDesired(cfg, r);
  const CostTerms bl = TuningCost(cfg, ControllerKind::kBaseline, des);
  EXPECT_NEAR(bl.linf, 0.447, 0.005);
  EXPECT_NEAR(bl.rms, 0.178, 0.005);
  EXPECT_NEAR(bl.control, 0.194, 0.005);
  const CostTerms mrac = TuningCost(cfg, ControllerKind::kMrac, des);
  EXPECT_FALSE(mrac.diverged);
  EXPECT_LT(mrac.linf + mrac.rms, 0.5 * (bl.linf + bl.rms));
}

}  // namespace
}  // namespace adaptune
