// Golden trajectories on the tuning command. tests/golden/trajectories_v1.csv was recorded with
// the version-1 program (before the two sigma): with both sigma of each law at the version-1
// value 0.01, desired, baseline, mrac and l1 reproduce it bit for bit. trajectories_v2.csv was
// recorded with the version-2 program before the controllers became plug-in blocks: the
// default config reproduces it bit for bit. Each holds, per controller and column, the sample
// count, an FNV-1a 64 digest of every sample's bits and every 500th sample (%.17g).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "adaptune/src/closed_loop.h"
#include "adaptune/src/command.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

struct GoldenColumn {
  size_t size = 0;
  std::string digest;
  std::vector<double> every500;
};

// controller -> column -> golden
std::map<std::string, std::map<std::string, GoldenColumn>> ReadGolden(
    const std::string& file = "trajectories_v1.csv") {
  std::ifstream in(std::string(ADAPTUNE_CONFIG_DIR) + "/../tests/golden/" + file);
  EXPECT_TRUE(in.good());
  std::map<std::string, std::map<std::string, GoldenColumn>> g;
  for (std::string line; std::getline(in, line);) {
    std::stringstream ss(line);
    std::string controller, column, size, digest, v;
    std::getline(ss, controller, ',');
    std::getline(ss, column, ',');
    std::getline(ss, size, ',');
    std::getline(ss, digest, ',');
    GoldenColumn& c = g[controller][column];
    c.size = std::stoul(size);
    c.digest = digest;
    while (std::getline(ss, v, ',')) c.every500.push_back(std::strtod(v.c_str(), nullptr));
  }
  return g;
}

std::string Digest(const std::vector<double>& v) {
  unsigned long long h = 1469598103934665603ULL;
  for (double d : v) {
    unsigned char b[8];
    std::memcpy(b, &d, 8);
    for (unsigned char x : b) {
      h ^= x;
      h *= 1099511628211ULL;
    }
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", h);
  return buf;
}

std::map<std::string, const std::vector<double>*> Columns(const Trajectory& t) {
  return {{"t", &t.t},
          {"r", &t.r},
          {"nz", &t.nz},
          {"q", &t.q},
          {"alpha", &t.alpha},
          {"eta", &t.eta},
          {"eta_rate", &t.eta_rate},
          {"eta_hat", &t.eta_hat},
          {"u_cmd", &t.u_cmd},
          {"u_c", &t.u_c},
          {"nz_m", &t.nz_m},
          {"q_m", &t.q_m},
          {"lambda_hat", &t.lambda_hat},
          {"theta_nz", &t.theta_nz},
          {"theta_q", &t.theta_q},
          {"theta_eI", &t.theta_eI}};
}

Trajectory RunCase(const CaseConfig& cfg, const std::string& name) {
  const ControllerKind k = ParseController(name);
  const ClosedLoop loop = k == ControllerKind::kDesired ? DesiredLoop(cfg) : ClosedLoop(cfg, k);
  return Simulate(loop, cfg, cfg.command, cfg.sim.horizon, Record::kAll).traj;
}

void ExpectGolden(const std::string& file, const CaseConfig& cfg) {
  const auto golden = ReadGolden(file);
  ASSERT_EQ(golden.size(), 4u);
  for (const char* name : {"desired", "baseline", "mrac", "l1"}) {
    SCOPED_TRACE(name);
    const Trajectory t = RunCase(cfg, name);
    const auto cols = Columns(t);
    ASSERT_EQ(golden.at(name).size(), cols.size());
    for (const auto& [column, g] : golden.at(name)) {
      const std::vector<double>& v = *cols.at(column);
      ASSERT_EQ(v.size(), g.size) << column;
      EXPECT_EQ(Digest(v), g.digest) << column;
      for (size_t i = 0; i < g.every500.size(); ++i)
        ASSERT_EQ(v[500 * i], g.every500[i]) << column << " sample " << 500 * i;
    }
  }
}

TEST(GoldenTrajectories, VersionOneSigmaReproducesVersionOneBitForBit) {
  ExpectGolden("trajectories_v1.csv",
               testing::PaperCase({"mrac.sigma_theta=0.01", "mrac.sigma_lambda=0.01",
                                   "l1.sigma_theta=0.01", "l1.sigma_lambda=0.01"}));
}

TEST(GoldenTrajectories, DefaultConfigReproducesTheVersionTwoRecordingBitForBit) {
  ExpectGolden("trajectories_v2.csv", testing::PaperCase());
}

// The version-2 sigma_theta = 1e6 changes the adaptive runs (theta leaks at Gamma sigma_theta
// = 1 1/s) and nothing else: the desired and baseline loops are still the golden ones.
TEST(GoldenTrajectories, VersionTwoSigmaChangesOnlyTheAdaptiveLoops) {
  const auto golden = ReadGolden();
  const CaseConfig cfg = testing::PaperCase();
  for (const char* name : {"desired", "baseline"})
    EXPECT_EQ(Digest(RunCase(cfg, name).nz), golden.at(name).at("nz").digest) << name;
  for (const char* name : {"mrac", "l1"}) {
    const Trajectory t = RunCase(cfg, name);
    EXPECT_NE(Digest(t.theta_eI), golden.at(name).at("theta_eI").digest) << name;
    // Leakage pulls theta back towards 0: at the end of the run it is smaller than without.
    const double v1_end = golden.at(name).at("theta_eI").every500.back();
    EXPECT_LT(std::abs(t.theta_eI.back()), std::abs(v1_end)) << name;
  }
}

}  // namespace
}  // namespace adaptune

namespace adaptune {
namespace {

// Case version 2, done-when: the default MRAC on a 1 g step held for 120 s without the pitch
// break no longer bursts (version 1: a 3.4 rad/s oscillation reaching 17 % of the step near
// 80 s): max |nz - 1| over 60-120 s below 1e-3 g (measured: 6.5e-7 g). With the version-1 sigma
// the same run leaves the band, so the check is not trivially met.
TEST(LongRun, DefaultMracDoesNotBurstOverTwoMinutes) {
  const auto late_error = [](const CaseConfig& cfg) {
    const SimulationResult run = Simulate(ClosedLoop(cfg, ControllerKind::kMrac), cfg,
                                          StepCommand(1.0, 1.0), 120.0, Record::kNz);
    EXPECT_TRUE(run.ok()) << run.Brief();
    double worst = 0.0;
    for (size_t i = 60000; i < run.traj.nz.size(); ++i)
      worst = std::max(worst, std::abs(run.traj.nz[i] - 1.0));
    return worst;
  };
  const double v2 = late_error(testing::PaperCase({"plant.pitch_break=false"}));
  EXPECT_LT(v2, 1e-3);
  const double v1 =
      late_error(testing::PaperCase({"plant.pitch_break=false", "mrac.sigma_theta=0.01"}));
  EXPECT_GT(v1, 1e-2) << "version-1 sigma: the burst";
  std::cout << "max |nz - 1| over 60-120 s: version 2 " << v2 << " g, version-1 sigma " << v1
            << " g\n";
}

}  // namespace
}  // namespace adaptune
