// Step metrics and handling-quality levels (docs/model.md section 10) on hand-made signals whose
// answers follow from the definitions by inspection.
#include "adaptune/evaluators/step_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "adaptune/src/config.h"
#include "adaptune/src/simulator.h"

namespace adaptune {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// t = 0, 0.25, ..., 6 (exact binary fractions); a unit step at t0 = 1.
struct Signal {
  std::vector<double> t, y;
};

Signal HandMade() {
  Signal s;
  // clang-format off
  const std::vector<std::pair<double, double>> pts = {
      {0.0, 0.0}, {0.25, 0.0}, {0.5, 0.0}, {0.75, 0.0},
      {1.0, 0.0},     // the step is applied here
      {1.25, 0.3}, {1.5, 0.6}, {1.75, 0.79},
      {2.0, 0.8},     // first sample with y >= 0.8 A: rise80 = 1.0 s (>= is inclusive)
      {2.25, 1.12},   // the peak: overshoot 0.12
      {2.5, 1.06},    // last sample outside the 5 % band
      {2.75, 1.04}, {3.0, 0.96},
      {3.25, 1.02},   // last sample outside the 1 % band
      {3.5, 1.009}, {3.75, 0.995}};
  // clang-format on
  for (const auto& [t, y] : pts) {
    s.t.push_back(t);
    s.y.push_back(y);
  }
  for (double t = 4.0; t <= 6.0; t += 0.25) {
    s.t.push_back(t);
    s.y.push_back(1.0);
  }
  return s;
}

TEST(StepMetrics, HandMadeSignalKnownAnswers) {
  const Signal s = HandMade();
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, 1.0);
  EXPECT_FALSE(m.diverged);
  EXPECT_NEAR(m.overshoot, 0.12, 1e-14);
  EXPECT_DOUBLE_EQ(m.rise80_s, 1.0);
  EXPECT_DOUBLE_EQ(m.settle5_s, 1.75);  // in band from t = 2.75 on
  EXPECT_DOUBLE_EQ(m.settle1_s, 2.5);   // in band from t = 3.5 on
  EXPECT_TRUE(m.risen());
  EXPECT_TRUE(m.settled5());
  EXPECT_TRUE(m.settled1());
}

// python-control's step_info definitions on the hand-made signal from the step on (t - 1 s):
// 10 % first reached at 0.25 s, 90 % at 1.25 s (the peak 1.12), the 2 % band last left at
// 2.25 s (1.02), so settled from the next sample, 2.5 s.
TEST(StepInfo, HandMadeSignalKnownAnswers) {
  const Signal s = HandMade();
  std::vector<double> t, y;
  for (size_t i = 4; i < s.t.size(); ++i) {
    t.push_back(s.t[i] - 1.0);
    y.push_back(s.y[i]);
  }
  const StepInfo i = ComputeStepInfo(t, y, 1.0);
  EXPECT_DOUBLE_EQ(i.rise_time, 1.0);
  EXPECT_DOUBLE_EQ(i.settling_time, 2.5);
  EXPECT_DOUBLE_EQ(i.settling_min, 0.96);
  EXPECT_DOUBLE_EQ(i.settling_max, 1.12);
  EXPECT_NEAR(i.overshoot, 12.0, 1e-12);
  EXPECT_EQ(i.undershoot, 0.0);
  EXPECT_DOUBLE_EQ(i.peak, 1.12);
  EXPECT_DOUBLE_EQ(i.peak_time, 1.25);
  EXPECT_EQ(i.steady_state_value, 1.0);
  // A negative step: the same characteristics, values mirrored.
  std::vector<double> minus(y.size());
  for (size_t k = 0; k < y.size(); ++k) minus[k] = -y[k];
  const StepInfo m = ComputeStepInfo(t, minus, -1.0);
  EXPECT_DOUBLE_EQ(m.rise_time, 1.0);
  EXPECT_DOUBLE_EQ(m.settling_time, 2.5);
  EXPECT_DOUBLE_EQ(m.settling_min, -1.12);
  EXPECT_DOUBLE_EQ(m.settling_max, 0.0);
  EXPECT_NEAR(m.overshoot, 12.0, 1e-12);
  EXPECT_DOUBLE_EQ(m.peak, 1.12);
}

// A response that first goes the wrong way (-0.25 of the final value) has 25 % undershoot; one
// that never reaches 90 % has no rise time; a final value of 0 gives NaN, as for an unstable
// system.
TEST(StepInfo, UndershootUnreachedRiseAndNoFinalValue) {
  const std::vector<double> t = {0, 1, 2, 3, 4};
  const StepInfo u = ComputeStepInfo(t, {0, -0.5, 1, 2, 2}, 2.0);
  EXPECT_DOUBLE_EQ(u.undershoot, 25.0);
  EXPECT_DOUBLE_EQ(u.rise_time, 1.0);  // 10 % first reached at t = 2, 90 % at t = 3
  EXPECT_DOUBLE_EQ(u.settling_time, 3.0);
  const StepInfo r = ComputeStepInfo(t, {0, 0.5, 0.6, 0.7, 0.8}, 1.0);
  EXPECT_TRUE(std::isnan(r.rise_time));
  EXPECT_TRUE(std::isnan(r.settling_min));
  EXPECT_TRUE(std::isnan(r.settling_time));
  const StepInfo z = ComputeStepInfo(t, {0, 1, 0, 1, 0}, 0.0);
  EXPECT_TRUE(std::isnan(z.overshoot));
  EXPECT_TRUE(std::isinf(z.peak));
  EXPECT_THROW(ComputeStepInfo(t, {0, 1}, 1.0), std::invalid_argument);
}

TEST(StepMetrics, AmplitudeScalesBandsAndOvershoot) {
  // The same shape for a 2.5 g step: every metric is unchanged.
  Signal s = HandMade();
  for (double& v : s.y) v *= 2.5;
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, 2.5);
  EXPECT_NEAR(m.overshoot, 0.12, 1e-14);
  EXPECT_DOUBLE_EQ(m.rise80_s, 1.0);
  EXPECT_DOUBLE_EQ(m.settle5_s, 1.75);
  EXPECT_DOUBLE_EQ(m.settle1_s, 2.5);
}

TEST(StepMetrics, NegativeStepMirrorsThePositiveOne) {
  Signal s = HandMade();
  for (double& v : s.y) v = -v;
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, -1.0);
  EXPECT_NEAR(m.overshoot, 0.12, 1e-14);
  EXPECT_DOUBLE_EQ(m.rise80_s, 1.0);
  EXPECT_DOUBLE_EQ(m.settle5_s, 1.75);
  EXPECT_DOUBLE_EQ(m.settle1_s, 2.5);
}

TEST(StepMetrics, NeverSettledAndNeverRisen) {
  Signal s = HandMade();
  s.y.back() = 1.03;  // the last sample leaves the 1 % band but stays in the 5 % band
  StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, 1.0);
  EXPECT_TRUE(m.settled5());
  EXPECT_DOUBLE_EQ(m.settle5_s, 1.75);
  EXPECT_FALSE(m.settled1());
  EXPECT_EQ(m.settle1_s, kInf);

  s.y.back() = 1.2;  // out of both bands at the end of the run
  m = ComputeStepMetrics(s.t, s.y, 1.0, 1.0);
  EXPECT_FALSE(m.settled5());
  EXPECT_FALSE(m.settled1());
  EXPECT_NEAR(m.overshoot, 0.2, 1e-14);

  // A sluggish response that never reaches 80 %: no rise, no settling, no overshoot.
  std::vector<double> y(s.t.size());
  for (size_t i = 0; i < y.size(); ++i) y[i] = s.t[i] < 1.0 ? 0.0 : 0.1 * (s.t[i] - 1.0);
  m = ComputeStepMetrics(s.t, y, 1.0, 1.0);
  EXPECT_FALSE(m.risen());
  EXPECT_EQ(m.rise80_s, kInf);
  EXPECT_EQ(m.overshoot, 0.0);
  EXPECT_FALSE(m.settled5());
  EXPECT_EQ(HandlingQualityLevel(m, CaseConfig{}.levels), 4);
}

TEST(StepMetrics, SamplesBeforeTheStepAreIgnored) {
  Signal s = HandMade();
  s.y[2] = 5.0;  // a spike at t = 0.5, before the step at t0 = 1: no overshoot from it
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, 1.0);
  EXPECT_NEAR(m.overshoot, 0.12, 1e-14);
  EXPECT_DOUBLE_EQ(m.rise80_s, 1.0);
}

TEST(StepMetrics, DivergedIsItsOwnStateAndWorseThanLevel3) {
  const Signal s = HandMade();
  const StepMetrics m = ComputeStepMetrics(s.t, s.y, 1.0, 1.0, /*diverged=*/true);
  EXPECT_TRUE(m.diverged);
  EXPECT_EQ(HandlingQualityLevel(m, CaseConfig{}.levels), 4);
  EXPECT_EQ(LevelName(4), "worse than 3");
  const Json j = ToJson(m);
  EXPECT_TRUE(j.at("diverged").get<bool>());
}

TEST(StepMetrics, BadInputsThrowWithAReason) {
  const Signal s = HandMade();
  try {
    ComputeStepMetrics(s.t, s.y, 1.0, 0.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("amplitude"), std::string::npos) << e.what();
  }
  std::vector<double> shorter(s.y.begin(), s.y.end() - 1);
  try {
    ComputeStepMetrics(s.t, shorter, 1.0, 1.0);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lengths"), std::string::npos) << e.what();
  }
}

TEST(StepMetrics, JsonMarksNeverReachedMetricsAsNull) {
  StepMetrics m;  // nothing reached
  const Json j = ToJson(m);
  EXPECT_TRUE(j.at("rise80_s").is_null());
  EXPECT_TRUE(j.at("settle1_s").is_null());
  EXPECT_FALSE(j.at("risen").get<bool>());
}

// Levels hold on strict inequalities: a metric exactly at level L's bound fails level L and
// falls to level L + 1; the next double below the bound keeps level L.
TEST(HandlingQualityLevel, BoundariesExactlyAtEachBound) {
  const auto levels = LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json").levels;
  EXPECT_DOUBLE_EQ(levels[0].overshoot, 0.10);
  EXPECT_DOUBLE_EQ(levels[2].settle1_s, 14.0);
  StepMetrics good;
  good.overshoot = 0.0;
  good.rise80_s = 1.0;
  good.settle5_s = 1.0;
  good.settle1_s = 1.0;
  ASSERT_EQ(HandlingQualityLevel(good, levels), 1);
  for (int level = 0; level < 3; ++level) {
    const LevelBound& b = levels[level];
    const double bounds[4] = {b.overshoot, b.rise80_s, b.settle5_s, b.settle1_s};
    for (int metric = 0; metric < 4; ++metric) {
      SCOPED_TRACE("level " + std::to_string(level + 1) + ", metric " + std::to_string(metric));
      auto with = [&](double v) {
        StepMetrics m = good;
        double* fields[4] = {&m.overshoot, &m.rise80_s, &m.settle5_s, &m.settle1_s};
        *fields[metric] = v;
        return HandlingQualityLevel(m, levels);
      };
      EXPECT_EQ(with(bounds[metric]), level + 2);  // at the bound: the next level (4 = worse)
      EXPECT_EQ(with(std::nextafter(bounds[metric], 0.0)), level + 1);
    }
  }
  // The measured desired-loop step (docs/model.md section 3) is level 1.
  StepMetrics desired;
  desired.overshoot = 0.0458;
  desired.rise80_s = 3.286;
  desired.settle5_s = 3.876;
  desired.settle1_s = 9.362;
  EXPECT_EQ(HandlingQualityLevel(desired, levels), 1);
}

}  // namespace
}  // namespace adaptune

namespace adaptune {
namespace {

// docs/model.md section 3: a 1 g step on the desired loop gives overshoot 4.58 %, 80 % rise 3.286
// s, 5 % settling 3.876 s, 1 % settling 9.362 s (level 1); with the pitch break the baseline
// overshoots by about 47 % and does not settle to 5 % within 25 s.
TEST(StepMetrics, DesiredLoopStepMatchesTheModelPage) {
  const CaseConfig cfg = LoadConfig(std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json");
  const CommandSpec step = StepCommand(1.0, 1.0);
  const SimulationResult des = Simulate(DesiredLoop(cfg), cfg, step, 31.0, Record::kAll);
  ASSERT_TRUE(des.ok()) << des.Brief();
  const StepMetrics m = ComputeStepMetrics(des.traj.t, des.traj.nz, 1.0, 1.0);
  EXPECT_NEAR(m.overshoot, 0.0458, 5e-5);
  EXPECT_NEAR(m.rise80_s, 3.286, 1.5e-3);
  EXPECT_NEAR(m.settle5_s, 3.876, 1.5e-3);
  EXPECT_NEAR(m.settle1_s, 9.362, 1.5e-3);
  EXPECT_EQ(HandlingQualityLevel(m, cfg.levels), 1);

  const SimulationResult pb =
      Simulate(ClosedLoop(cfg, ControllerKind::kBaseline), cfg, step, 26.0, Record::kAll);
  ASSERT_TRUE(pb.ok()) << pb.Brief();
  const StepMetrics mb = ComputeStepMetrics(pb.traj.t, pb.traj.nz, 1.0, 1.0);
  EXPECT_NEAR(mb.overshoot, 0.47, 0.02);
  EXPECT_FALSE(mb.settled5());
  EXPECT_EQ(HandlingQualityLevel(mb, cfg.levels), 4);
}

}  // namespace
}  // namespace adaptune
