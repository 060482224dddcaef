// MRAC without hedging: equal to MRAC with its hedge term forced to zero (to round-off), not
// equal to MRAC with hedging (the term acts), registered with its own config section and
// tunable gains.
#include "adaptune/src/controllers/mrac_nohedge.h"

#include <gtest/gtest.h>

#include <cmath>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/simulator.h"
#include "adaptune/tuner/tuning_problem.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  EXPECT_EQ(a.size(), b.size());
  double m = 0.0;
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

const ControllerKind kNoHedge = ParseController("mrac_nohedge");

SimulationResult RunLoop(const CaseConfig& cfg, ControllerKind kind) {
  return Simulate(ClosedLoop(cfg, kind), cfg, cfg.command, cfg.sim.horizon, Record::kAll);
}

// The same adaptation gains in both sections, active, on the tuning command with the pitch
// break. Without hedging, Gamma = 1e-6 (the default) diverges (below), so these are 10 times
// smaller.
CaseConfig Active(double hedge) {
  CaseConfig cfg = testing::PaperCase();
  AdaptiveParams a = testing::MracOf(cfg);
  a.gamma = Eigen::Vector3d(1e-7, 1e-7, 1e-7);
  a.gamma_lambda = 0.05;
  testing::MracOf(cfg) = a;
  ParamsOf<controllers::MracNoHedge>(&cfg) = a;
  ParamsOf<controllers::Mrac>(&cfg).hedge = hedge;
  return cfg;
}

TEST(MracNoHedge, EqualsMracWithTheHedgeTermForcedToZero) {
  const CaseConfig cfg = Active(0.0);
  const SimulationResult nohedge = RunLoop(cfg, kNoHedge);
  const SimulationResult zeroed = RunLoop(cfg, ControllerKind::kMrac);
  ASSERT_TRUE(nohedge.ok() && zeroed.ok());
  EXPECT_LT(MaxAbsDiff(nohedge.traj.nz, zeroed.traj.nz), 1e-12);
  EXPECT_LT(MaxAbsDiff(nohedge.traj.nz_m, zeroed.traj.nz_m), 1e-12);
  EXPECT_LT(MaxAbsDiff(nohedge.traj.theta_nz, zeroed.traj.theta_nz), 1e-15);
  EXPECT_LT(MaxAbsDiff(nohedge.traj.lambda_hat, zeroed.traj.lambda_hat), 1e-12);
  // Adaptation acts in both.
  EXPECT_GT(
      [&] {
        double m = 0;
        for (double v : nohedge.traj.theta_nz) m = std::max(m, std::abs(v));
        return m;
      }(),
      1e-5);
}

TEST(MracNoHedge, DiffersFromMracWithHedging) {
  const CaseConfig cfg = Active(1.0);
  const SimulationResult nohedge = RunLoop(cfg, kNoHedge);
  const SimulationResult hedged = RunLoop(cfg, ControllerKind::kMrac);
  ASSERT_TRUE(nohedge.ok() && hedged.ok());
  // The hedged reference model follows the channel's deficiency; the unhedged one does not.
  EXPECT_GT(MaxAbsDiff(nohedge.traj.nz_m, hedged.traj.nz_m), 1e-3);
  EXPECT_GT(MaxAbsDiff(nohedge.traj.nz, hedged.traj.nz), 1e-4);
  // The hedge factor 1 is MRAC with hedging exactly (the test hook costs nothing).
  const SimulationResult again = RunLoop(Active(1.0), ControllerKind::kMrac);
  EXPECT_EQ(again.traj.nz, hedged.traj.nz);
}

// What hedging buys, measured at the default gains (Gamma = 1e-6 I): with hedging the loop
// tracks (J = 0.17), without it the adaptive law treats the input channel's lag as a tracking
// error and the loop diverges on the tuning command (|nz| > 50 g at 12.3 s); at zero delay it is
// already unstable on the margin plant.
TEST(MracNoHedge, WithoutHedgingTheDefaultGainsDiverge) {
  const CaseConfig cfg = testing::PaperCase();
  const SimulationResult hedged = RunLoop(cfg, ControllerKind::kMrac);
  const SimulationResult nohedge = RunLoop(cfg, kNoHedge);
  EXPECT_TRUE(hedged.ok());
  EXPECT_FALSE(nohedge.ok());
  EXPECT_NEAR(nohedge.t_end, 12.285, 0.01);
}

TEST(MracNoHedge, RegisteredWithItsSectionAndTunableGains) {
  EXPECT_EQ(std::string(Name(kNoHedge)), "mrac_nohedge");
  EXPECT_TRUE(IsAdaptive(kNoHedge));
  EXPECT_EQ(tuner::TunablePaths(kNoHedge),
            (std::vector<std::string>{"mrac_nohedge.gamma[0]", "mrac_nohedge.gamma[1]",
                                      "mrac_nohedge.gamma[2]", "mrac_nohedge.gamma_lambda"}));
  const CaseConfig cfg = testing::PaperCase({"mrac_nohedge.gamma=[3e-6,1e-6,1e-6]"});
  EXPECT_EQ(ParamsOf<controllers::MracNoHedge>(cfg).gamma[0], 3e-6);
  EXPECT_EQ(ParamsOf<controllers::MracNoHedge>(cfg).sigma_theta, 1e6);
  Json j = testing::PaperJson();
  j["mrac_nohedge"].erase("sigma_lambda");
  try {
    ParseConfig(j);
    FAIL() << "a missing key was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "mrac_nohedge.sigma_lambda: missing key");
  }
  // A tuning problem over its genes sets its own section and nothing else.
  const tuner::TuningProblem p(cfg, kNoHedge, tuner::DefaultGenes(kNoHedge));
  const CaseConfig c = p.Apply({-5.0, -6.0, -6.0, -2.0});
  EXPECT_NEAR(ParamsOf<controllers::MracNoHedge>(c).gamma[0], 1e-5, 1e-20);
  EXPECT_EQ(testing::MracOf(c).gamma, testing::MracOf(cfg).gamma);
}

}  // namespace
}  // namespace adaptune
