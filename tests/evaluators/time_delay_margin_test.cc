// Time-delay margin by simulation (MODEL.md section 12) against the analytic margin, and the
// search's own bookkeeping.
#include "evaluators/time_delay_margin.h"

#include <gtest/gtest.h>
#include <oneapi/tbb/task_arena.h>

#include <cmath>

#include "evaluators/analytic_margins.h"
#include "src/config.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

// The verdicts a search records must tell one consistent story: every delay at or below the
// reported margin was stable, a delay within one resolution above it was tried and failed (and
// fails again when rerun: the verdicts are deterministic). For an LTI loop instability is
// monotone in the delay beyond the margin, so a fresh run at margin + resolution fails too. The
// adaptive loops are not monotone there: on the paper case MRAC diverges at 0.450 s, is
// "stable" at 0.451 s (peak 28 g, then 2 g) and diverges from 0.452 s on, so for them only the
// recorded bracket is checked.
void ExpectConsistentVerdicts(const CaseConfig& cfg, ControllerKind kind, const TdmResult& r) {
  ASSERT_FALSE(r.at_least);
  ASSERT_FALSE(r.tried.empty());
  EXPECT_EQ(r.tried.front().tau, 0.0);
  double lowest_unstable = std::numeric_limits<double>::infinity();
  bool margin_tried_stable = false;
  for (const DelayVerdict& v : r.tried) {
    if (v.tau <= r.margin_s) {
      EXPECT_TRUE(v.stable) << "tau = " << v.tau << " below the margin";
    }
    if (!v.stable) lowest_unstable = std::min(lowest_unstable, v.tau);
    if (v.tau == r.margin_s && v.stable) margin_tried_stable = true;
  }
  EXPECT_TRUE(margin_tried_stable || r.margin_s == 0.0);
  EXPECT_GT(lowest_unstable, r.margin_s);
  EXPECT_LE(lowest_unstable - r.margin_s, cfg.tdm.resolution * (1 + 1e-9));
  EXPECT_FALSE(CheckDelay(cfg, kind, lowest_unstable).stable) << "rerun at " << lowest_unstable;
  if (!IsAdaptive(kind)) {
    const DelayVerdict above = CheckDelay(cfg, kind, r.margin_s + cfg.tdm.resolution);
    EXPECT_FALSE(above.stable) << "margin + resolution = " << r.margin_s + cfg.tdm.resolution;
  }
  // Search cost: the scan up to the failing step, then the bisection of one scan interval.
  ASSERT_GT(r.margin_s, 0.0);
  const int bisections =
      static_cast<int>(std::ceil(std::log2(cfg.tdm.scan_step / cfg.tdm.resolution) - 1e-9));
  const int scanned = static_cast<int>(std::floor(r.margin_s / cfg.tdm.scan_step + 1e-9)) + 2;
  EXPECT_EQ(r.simulations(), scanned + bisections);
}

// MODEL.md section 12: for an LTI loop the simulated margin agrees with the analytic one
// (minimum over gain crossovers of PM / omega_c) within 10 ms.
TEST(TimeDelayMargin, SimulatedMatchesAnalyticOnTheDesiredLoop) {
  const CaseConfig cfg = PaperCase();
  const TdmResult sim = TimeDelayMargin(cfg, ControllerKind::kDesired);
  const LoopMargins an = AnalyticMargins(cfg, ControllerKind::kDesired);
  EXPECT_NEAR(sim.margin_s, an.time_delay_margin_s, 0.010);
  EXPECT_NEAR(an.time_delay_margin_s, 1.185, 0.003);
  ExpectConsistentVerdicts(cfg, ControllerKind::kDesired, sim);
  const Json j = ToJson(sim);
  EXPECT_TRUE(j.at("time_delay_margin_s").is_number());
  EXPECT_EQ(j.at("tried").size(), sim.tried.size());
}

// The same agreement on a baseline loop whose true plant is off-nominal (and so differs from
// the desired loop): the analytic and simulated margins both follow the truth.
TEST(TimeDelayMargin, SimulatedMatchesAnalyticOnAnOffNominalBaseline) {
  const CaseConfig cfg = PaperCase({"plant.Ma=-0.2", "plant.Mq=-1.0"});
  const TdmResult sim = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  const LoopMargins an = AnalyticMargins(cfg, ControllerKind::kBaseline);
  const LoopMargins des = AnalyticMargins(cfg, ControllerKind::kDesired);
  EXPECT_GT(std::abs(an.time_delay_margin_s - des.time_delay_margin_s), 0.02);
  EXPECT_NEAR(sim.margin_s, an.time_delay_margin_s, 0.010);
}

// MODEL.md sections 12-13: the adaptive loops at the default gains have a finite margin, below
// the baseline's, and their search records a consistent verdict sequence.
TEST(TimeDelayMargin, AdaptiveLoopsAtDefaultGains) {
  const CaseConfig cfg = PaperCase();
  const TdmResult base = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  ASSERT_FALSE(base.at_least);
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const TdmResult r = TimeDelayMargin(cfg, kind);
    EXPECT_FALSE(r.at_least);
    EXPECT_TRUE(std::isfinite(r.margin_s));
    EXPECT_GT(r.margin_s, cfg.tdm.required);  // "stable with a 0.3 s delay" at Gamma = 1e-6
    EXPECT_LT(r.margin_s, base.margin_s);
    ExpectConsistentVerdicts(cfg, kind, r);
  }
}

// The tuner's question costs at most 8 simulations for a loop whose margin exceeds 0.3 s.
TEST(CheckDelayMargin, CostsAtMostEightSimulationsWhenSatisfied) {
  const CaseConfig cfg = PaperCase();
  for (ControllerKind kind :
       {ControllerKind::kBaseline, ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const TdmCheck c = CheckDelayMargin(cfg, kind, cfg.tdm.required);
    EXPECT_TRUE(c.satisfied);
    EXPECT_LE(c.simulations(), 8);
    EXPECT_DOUBLE_EQ(c.margin_s, cfg.tdm.required);
    EXPECT_DOUBLE_EQ(c.tried.back().tau, cfg.tdm.required);
    for (const auto& v : c.tried) EXPECT_TRUE(v.stable);
    EXPECT_EQ(c.MarginJson(), Json(">= 0.3"));
  }
}

// When the requirement is not met the check answers with the margin itself (so the violation
// can be graded), identical to the full search's.
TEST(CheckDelayMargin, ViolationIsGradedByTheMarginItself) {
  const CaseConfig cfg = PaperCase();
  const TdmResult full = TimeDelayMargin(cfg, ControllerKind::kMrac);
  const TdmCheck c = CheckDelayMargin(cfg, ControllerKind::kMrac, 1.0);
  EXPECT_FALSE(c.satisfied);
  EXPECT_EQ(c.margin_s, full.margin_s);
  EXPECT_EQ(c.simulations(), full.simulations());
  EXPECT_TRUE(c.MarginJson().is_number());
}

// MODEL.md section 13: MRAC at Gamma = 4e-6 is not stable with a 0.3 s delay.
TEST(CheckDelayMargin, HighGainMracViolatesTheConstraint) {
  const CaseConfig cfg = PaperCase({"mrac.gamma=[4e-6,4e-6,4e-6]"});
  const TdmCheck c = CheckDelayMargin(cfg, ControllerKind::kMrac, cfg.tdm.required);
  EXPECT_FALSE(c.satisfied);
  EXPECT_LT(c.margin_s, cfg.tdm.required);
  EXPECT_TRUE(c.tried.front().stable);  // stable without delay; the delay breaks it
  EXPECT_GT(c.margin_s, 0.0);
}

// A margin beyond the scan is reported as ">= max_delay", never as a number.
TEST(TimeDelayMargin, BeyondTheScanIsReportedAsALowerBound) {
  const CaseConfig cfg = PaperCase({"tdm.max_delay=0.5"});
  const TdmResult r = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  EXPECT_TRUE(r.at_least);
  EXPECT_DOUBLE_EQ(r.margin_s, 0.5);
  EXPECT_EQ(r.simulations(), 11);  // 0, 0.05, ..., 0.5
  EXPECT_EQ(r.MarginJson(), Json(">= 0.5"));
  EXPECT_EQ(ToJson(r).at("time_delay_margin_s"), Json(">= 0.5"));
}

// The scan's delayed runs are tasks that a second thread may take ahead of order; what it runs
// past the first unstable delay is dropped, so the search records exactly the sequential
// search's verdicts. Checked where the scan stops early (MRAC at Gamma = 4e-6 fails at 0.3 s,
// the full searches fail mid-scan) and where it does not (the baseline's check).
TEST(TimeDelayMargin, SameVerdictsWithOneOrTwoThreads) {
  auto same = [](const std::vector<DelayVerdict>& a, const std::vector<DelayVerdict>& b) {
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].tau, b[i].tau) << i;
      EXPECT_EQ(a[i].stable, b[i].stable) << i;
      EXPECT_EQ(a[i].diverged, b[i].diverged) << i;
      EXPECT_EQ(a[i].peak_previous, b[i].peak_previous) << i;
      EXPECT_EQ(a[i].peak_last, b[i].peak_last) << i;
    }
  };
  oneapi::tbb::task_arena one(1), two(2);
  const CaseConfig high = PaperCase({"mrac.gamma=[4e-6,4e-6,4e-6]"});
  const CaseConfig paper = PaperCase();
  for (const auto& [cfg, kind] :
       {std::pair{high, ControllerKind::kMrac}, std::pair{paper, ControllerKind::kBaseline},
        std::pair{paper, ControllerKind::kL1}}) {
    SCOPED_TRACE(Name(kind));
    TdmCheck c1, c2;
    TdmResult r1, r2;
    one.execute([&] {
      c1 = CheckDelayMargin(cfg, kind, cfg.tdm.required);
      r1 = TimeDelayMargin(cfg, kind);
    });
    two.execute([&] {
      c2 = CheckDelayMargin(cfg, kind, cfg.tdm.required);
      r2 = TimeDelayMargin(cfg, kind);
    });
    EXPECT_EQ(c1.satisfied, c2.satisfied);
    EXPECT_EQ(c1.margin_s, c2.margin_s);
    same(c1.tried, c2.tried);
    EXPECT_EQ(r1.margin_s, r2.margin_s);
    same(r1.tried, r2.tried);
  }
  // The first case stops its check's scan early; the others scan past the requirement.
  const TdmCheck early = CheckDelayMargin(high, ControllerKind::kMrac, high.tdm.required);
  EXPECT_FALSE(early.satisfied);
}

// One verdict by hand: the envelope test over the two last windows.
TEST(CheckDelay, VerdictReadsTheTwoLastWindows) {
  const CaseConfig cfg = PaperCase();
  const DelayVerdict v0 = CheckDelay(cfg, ControllerKind::kBaseline, 0.0);
  EXPECT_TRUE(v0.stable);
  EXPECT_FALSE(v0.diverged);
  EXPECT_LE(v0.peak_last, v0.peak_previous);
  const DelayVerdict v = CheckDelay(cfg, ControllerKind::kBaseline, 1.5);
  EXPECT_FALSE(v.stable);
  EXPECT_TRUE(v.diverged || v.peak_last > v.peak_previous);
  EXPECT_GE(v.peak_last, cfg.tdm.quiet_g);
}

}  // namespace
}  // namespace adaptune
