// Time-delay margin by simulation (docs/model.md section 12, version 2) against the analytic
// margin, the search's own bookkeeping, the stability strip and the HQ delay margin.
#include "adaptune/evaluators/time_delay_margin.h"

#include <gtest/gtest.h>
#include <oneapi/tbb/task_arena.h>

#include <cmath>

#include "adaptune/evaluators/analytic_margins.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/src/config.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

// The verdicts a search records must tell one consistent story: every delay at or below the
// reported margin was stable, a delay within one resolution above it was tried and failed (and
// fails again when rerun: the verdicts are deterministic). For an LTI loop instability is
// monotone in the delay beyond the margin, so a fresh run at margin + resolution fails too. The
// adaptive loops need not be monotone there (under version 1, MRAC diverged at 0.450 s, was
// "stable" at 0.451 s and diverged from 0.452 s on), so for them only the recorded bracket is
// checked.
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

// Section 12: for an LTI loop the simulated margin agrees with the analytic one (minimum over
// gain crossovers of PM / omega_c) within 3 ms under version 2 (measured: 1.185 s both).
TEST(TimeDelayMargin, SimulatedMatchesAnalyticOnTheDesiredLoop) {
  const CaseConfig cfg = PaperCase();
  const TdmResult sim = TimeDelayMargin(cfg, ControllerKind::kDesired);
  const LoopMargins an = AnalyticMargins(cfg, ControllerKind::kDesired);
  EXPECT_NEAR(sim.margin_s, an.time_delay_margin_s, 0.003);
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
  EXPECT_NEAR(sim.margin_s, an.time_delay_margin_s, 0.003);
}

// The baseline on the case plant (no pitch break for the margin) is the desired loop: 1.185 s.
TEST(TimeDelayMargin, BaselineWithinThreeMillisecondsOfTheAnalyticMargin) {
  const CaseConfig cfg = PaperCase();
  const TdmResult sim = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  EXPECT_NEAR(sim.margin_s, 1.185, 0.003);
  EXPECT_NEAR(sim.margin_s, AnalyticMargins(cfg, ControllerKind::kBaseline).time_delay_margin_s,
              0.003);
  ExpectConsistentVerdicts(cfg, ControllerKind::kBaseline, sim);
}

// Sections 6 and 12-13: the adaptive loops at the default gains (Gamma = 1e-6 I) have a finite
// margin below the baseline's, and their search records a consistent verdict sequence. With
// the version-2 leakage (sigma_theta = 1e6: Gamma sigma_theta = 1 1/s, next to the 0.79 rad/s
// crossover) MRAC's margin is 0.264 s and L1's 0.328 s (measured); with the inert version-1
// sigma = 0.01 both exceed 0.4 s. So "stable with a 0.3 s delay at Gamma = 1e-6" holds for L1
// only under version 2 (docs/model.md, findings).
TEST(TimeDelayMargin, AdaptiveLoopsAtDefaultGains) {
  const CaseConfig cfg = PaperCase();
  const TdmResult base = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  ASSERT_FALSE(base.at_least);
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const TdmResult r = TimeDelayMargin(cfg, kind);
    EXPECT_FALSE(r.at_least);
    EXPECT_TRUE(std::isfinite(r.margin_s));
    EXPECT_GT(r.margin_s, 0.2);
    EXPECT_LT(r.margin_s, base.margin_s);
    ExpectConsistentVerdicts(cfg, kind, r);
  }
  EXPECT_NEAR(TimeDelayMargin(cfg, ControllerKind::kMrac).margin_s, 0.264, 0.003);
  EXPECT_NEAR(TimeDelayMargin(cfg, ControllerKind::kL1).margin_s, 0.328, 0.003);
  const CaseConfig v1_sigma = PaperCase({"mrac.sigma_theta=0.01", "l1.sigma_theta=0.01"});
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1})
    EXPECT_GT(TimeDelayMargin(v1_sigma, kind).margin_s, 0.4) << Name(kind);
}

// The done-when of case version 2: on the default config no delay inside [0, margin] of a
// 2 ms strip is unstable, for MRAC and L1 (the version-1 test found a "failure" at 0.116 s of
// MRAC's 0.448 s margin). The CI profile strips every 6 ms instead of every 2 ms.
TEST(StabilityStrip, NoPocketBelowTheMarginAtDefaultGains) {
  const CaseConfig cfg = PaperCase();
  const double grid = testing::CiProfile() ? 0.006 : 0.002;
  for (ControllerKind kind : {ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const TdmResult r = TimeDelayMargin(cfg, kind);
    const int n = static_cast<int>(std::floor(r.margin_s / grid + 1e-9)) + 1;
    std::vector<double> taus = DelayGrid(grid, n);
    taus.push_back(r.margin_s);
    const std::vector<DelayVerdict> strip = StabilityStrip(cfg, kind, taus);
    ASSERT_EQ(strip.size(), taus.size());
    for (const auto& v : strip) EXPECT_TRUE(v.stable) << "unstable at " << v.tau;
    // And just above the margin the loop fails: the strip is not trivially stable.
    EXPECT_FALSE(CheckDelay(cfg, kind, r.margin_s + 0.01).stable);
  }
}

// A strip runs every delay, in order, whatever fails in between, and equals the single runs.
TEST(StabilityStrip, EveryDelayInOrderAsSingleRuns) {
  const CaseConfig cfg = PaperCase();
  const std::vector<double> taus{0.0, 0.3, 0.1, 0.25};
  oneapi::tbb::task_arena two(2);
  std::vector<DelayVerdict> strip;
  two.execute([&] { strip = StabilityStrip(cfg, ControllerKind::kMrac, taus); });
  ASSERT_EQ(strip.size(), taus.size());
  int unstable = 0;
  for (size_t i = 0; i < taus.size(); ++i) {
    const DelayVerdict one = CheckDelay(cfg, ControllerKind::kMrac, taus[i]);
    EXPECT_EQ(strip[i].tau, taus[i]);
    EXPECT_EQ(strip[i].stable, one.stable);
    EXPECT_EQ(strip[i].peak_first, one.peak_first);
    EXPECT_EQ(strip[i].peak_last, one.peak_last);
    unstable += !one.stable;
  }
  EXPECT_TRUE(strip[0].stable);
  EXPECT_EQ(unstable, 1);  // 0.3 s breaks the default MRAC (margin 0.264 s)
  EXPECT_FALSE(strip[1].stable);
}

// The delay grid is k * step rounded to 1e-12 s: 0.3 is exactly 0.3.
TEST(DelayGrid, RoundedMultiplesOfTheStep) {
  const std::vector<double> g = DelayGrid(0.01, 31);
  ASSERT_EQ(g.size(), 31u);
  EXPECT_EQ(g[0], 0.0);
  EXPECT_EQ(g[30], 0.3);
  EXPECT_EQ(g[7], 0.07);
  EXPECT_NE(6 * 0.05, 0.3);  // why the rounding is there: 0.30000000000000004
  EXPECT_EQ(DelayGrid(0.05, 7)[6], 0.3);
}

// Version 1 of the test stays reachable through config values: horizon 36 s, windows [16, 26]
// and [26, 36], scan 0.05 s, with the version-1 sigma (0.01 for both laws) gives the margins
// that version 1 reported (measured with the version-1 program on the same case).
TEST(TimeDelayMargin, VersionOneThroughConfigValues) {
  const CaseConfig v1 =
      PaperCase({"tdm.horizon=36", "tdm.first_window=[16,26]", "tdm.last_window=[26,36]",
                 "tdm.scan_step=0.05", "mrac.sigma_theta=0.01", "l1.sigma_theta=0.01"});
  EXPECT_NEAR(TimeDelayMargin(v1, ControllerKind::kBaseline).margin_s, 1.184375, 1e-12);
  EXPECT_NEAR(TimeDelayMargin(v1, ControllerKind::kMrac).margin_s, 0.4484375, 1e-12);
  EXPECT_NEAR(TimeDelayMargin(v1, ControllerKind::kL1).margin_s, 0.496875, 1e-12);
}

// The HQ delay margin against the levels of single runs of the map's 1 g step: the margin of
// level L is the last grid delay before the first one worse than L, the margins grow with L
// and lie below the stability margin. The scan runs in chunks of the batched kernel's lanes:
// every delay's outcome is the single run's, bit for bit.
TEST(HqDelayMargin, AgreesWithTheLevelsOfSingleRuns) {
  const std::uint64_t fallbacks = BatchFallbacks();
  const CaseConfig cfg = PaperCase();
  for (ControllerKind kind :
       {ControllerKind::kBaseline, ControllerKind::kMrac, ControllerKind::kL1}) {
    SCOPED_TRACE(Name(kind));
    const HqDelayMargin h = HqDelayMargins(cfg, kind);
    ASSERT_FALSE(h.taus.empty());
    EXPECT_EQ(h.taus.size(), h.levels.size());
    EXPECT_EQ(h.levels.back(), 4);  // the scan stops at the first delay worse than level 3
    const MapParams p = ReadMapParams(cfg);
    const PlantParams truth = MakeCell(cfg, p, {}, {}).truth;
    for (size_t i = 0; i < h.taus.size(); ++i) {
      EXPECT_EQ(h.taus[i], DelayGrid(h.grid_s, static_cast<int>(i) + 1).back());
      const CellOutcome c =
          EvaluateStep(cfg, p, ClosedLoop(cfg, kind, truth, h.taus[i]), p.step_amplitude);
      EXPECT_EQ(c.level, h.levels[i]) << "tau " << h.taus[i];
      if (i + 1 < h.taus.size()) {
        EXPECT_LE(h.levels[i], 3) << "tau " << h.taus[i];
      }
    }
    std::optional<double> previous;
    const double margin = TimeDelayMargin(cfg, kind).margin_s;
    for (int L = 1; L <= 3; ++L) {
      const auto& m = h.margin_s[L - 1];
      if (!m) {
        EXPECT_GT(h.levels[0], L);
        continue;
      }
      for (size_t i = 0; i < h.taus.size() && h.taus[i] <= *m; ++i) EXPECT_LE(h.levels[i], L);
      const size_t next = static_cast<size_t>(std::llround(*m / h.grid_s)) + 1;
      ASSERT_LT(next, h.levels.size());
      EXPECT_GT(h.levels[next], L);
      if (previous) {
        EXPECT_GE(*m, *previous);
      }
      previous = m;
      EXPECT_LT(*m, margin);
    }
  }
  // Measured on the baseline: level 1 is lost at 0.02 s (its 1 % settling is 9.36 s without
  // delay against a 10 s bound), level 2 at 0.07 s and level 3 at 0.19 s.
  const HqDelayMargin b = HqDelayMargins(cfg, ControllerKind::kBaseline);
  EXPECT_EQ(b.MarginJson(), Json({{"level_1", 0.01}, {"level_2", 0.06}, {"level_3", 0.18}}));
  EXPECT_EQ(BatchFallbacks(), fallbacks);
}

// The tuner's question costs ceil(required / scan_step) + 1 simulations for a loop that meets
// it: 31 under version 2 (0.01 s scan), 7 with the tuner's 0.05 s screen.
TEST(CheckDelayMargin, CostsTheScanUpToTheRequirementWhenSatisfied) {
  for (const double step : {0.01, 0.05}) {
    const CaseConfig cfg = PaperCase({"tdm.scan_step=" + FormatNumber(step)});
    for (ControllerKind kind : {ControllerKind::kBaseline, ControllerKind::kL1}) {
      SCOPED_TRACE(Name(kind));
      const TdmCheck c = CheckDelayMargin(cfg, kind, cfg.tdm.required);
      EXPECT_TRUE(c.satisfied);
      EXPECT_EQ(c.simulations(), static_cast<int>(std::lround(0.3 / step)) + 1);
      EXPECT_DOUBLE_EQ(c.margin_s, cfg.tdm.required);
      EXPECT_EQ(c.tried.back().tau, cfg.tdm.required);
      for (const auto& v : c.tried) EXPECT_TRUE(v.stable);
      EXPECT_EQ(c.MarginJson(), Json(">= 0.3"));
    }
  }
}

// The verification grid check stops at the first unstable delay and reports it.
TEST(CheckDelayGrid, PassesOrNamesTheFirstUnstableDelay) {
  const CaseConfig cfg = PaperCase();
  const GridCheck ok = CheckDelayGrid(cfg, ControllerKind::kL1, 0.3, 0.01);
  EXPECT_TRUE(ok.passed);
  EXPECT_EQ(ok.runs, 31);
  EXPECT_FALSE(ok.first_unstable_s);
  const GridCheck bad = CheckDelayGrid(cfg, ControllerKind::kMrac, 0.3, 0.01);
  EXPECT_FALSE(bad.passed);
  ASSERT_TRUE(bad.first_unstable_s);
  EXPECT_NEAR(*bad.first_unstable_s, 0.27, 1e-12);  // MRAC's margin is 0.264 s
  EXPECT_EQ(bad.runs, 28);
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

// Section 13 said "MRAC at Gamma = 4e-6 is not stable with a 0.3 s delay": true with the
// version-1 sigma (0.01, inert). Under version 2 the leakage rate Gamma sigma_theta grows with
// Gamma, and MRAC at 4e-6 keeps 0.349 s (measured) while the default 1e-6 keeps only 0.264 s.
TEST(CheckDelayMargin, HighGainMracViolatesTheConstraintOnlyWithTheVersionOneSigma) {
  const CaseConfig v1 = PaperCase({"mrac.gamma=[4e-6,4e-6,4e-6]", "mrac.sigma_theta=0.01"});
  const TdmCheck c = CheckDelayMargin(v1, ControllerKind::kMrac, v1.tdm.required);
  EXPECT_FALSE(c.satisfied);
  EXPECT_LT(c.margin_s, v1.tdm.required);
  EXPECT_TRUE(c.tried.front().stable);  // stable without delay; the delay breaks it
  EXPECT_GT(c.margin_s, 0.0);
  const CaseConfig v2 = PaperCase({"mrac.gamma=[4e-6,4e-6,4e-6]"});
  EXPECT_TRUE(CheckDelayMargin(v2, ControllerKind::kMrac, v2.tdm.required).satisfied);
  EXPECT_NEAR(TimeDelayMargin(v2, ControllerKind::kMrac).margin_s, 0.349, 0.003);
  const CaseConfig paper = PaperCase();
  EXPECT_FALSE(CheckDelayMargin(paper, ControllerKind::kMrac, paper.tdm.required).satisfied);
}

// A margin beyond the scan is reported as ">= max_delay", never as a number.
TEST(TimeDelayMargin, BeyondTheScanIsReportedAsALowerBound) {
  const CaseConfig cfg = PaperCase({"tdm.max_delay=0.5"});
  const TdmResult r = TimeDelayMargin(cfg, ControllerKind::kBaseline);
  EXPECT_TRUE(r.at_least);
  EXPECT_EQ(r.margin_s, 0.5);
  EXPECT_EQ(r.simulations(), 51);  // 0, 0.01, ..., 0.5
  EXPECT_EQ(r.MarginJson(), Json(">= 0.5"));
  EXPECT_EQ(ToJson(r).at("time_delay_margin_s"), Json(">= 0.5"));
}

// Verdict for verdict, every field.
void ExpectSameVerdicts(const std::vector<DelayVerdict>& a, const std::vector<DelayVerdict>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].tau, b[i].tau) << i;
    EXPECT_EQ(a[i].stable, b[i].stable) << i;
    EXPECT_EQ(a[i].diverged, b[i].diverged) << i;
    EXPECT_EQ(a[i].peak_first, b[i].peak_first) << i;
    EXPECT_EQ(a[i].peak_last, b[i].peak_last) << i;
  }
}

// The scan's delayed runs are tasks that a second thread may take ahead of order; what it runs
// past the first unstable delay is dropped, so the search records exactly the sequential
// search's verdicts. Checked where the scan stops early (the default MRAC fails at 0.27 s, the
// full searches fail mid-scan) and where it does not (the baseline's check).
TEST(TimeDelayMargin, SameVerdictsWithOneOrTwoThreads) {
  oneapi::tbb::task_arena one(1), two(2);
  const CaseConfig paper = PaperCase();
  const CaseConfig& high = paper;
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
    ExpectSameVerdicts(c1.tried, c2.tried);
    EXPECT_EQ(r1.margin_s, r2.margin_s);
    ExpectSameVerdicts(r1.tried, r2.tried);
  }
  // The first case stops its check's scan early; the others scan past the requirement.
  const TdmCheck early = CheckDelayMargin(high, ControllerKind::kMrac, high.tdm.required);
  EXPECT_FALSE(early.satisfied);
}

// The scans run their delays as lanes of the batched kernel (CheckDelays, in chunks of one
// register's width): every verdict equals the single run's, bit for bit, and the search records
// what the one-delay-after-the-other scan records, for every registered controller (the default
// gains of mrac_nohedge diverge at every delay: a chunk of diverged lanes).
TEST(CheckDelays, LanesGiveTheSingleRunsVerdictsAndTheSequentialScan) {
  const CaseConfig cfg = PaperCase();
  const std::vector<double> taus = DelayGrid(0.05, 13);  // 0 to 0.6 s
  for (ControllerKind kind : AllControllers()) {
    SCOPED_TRACE(Name(kind));
    const std::vector<DelayVerdict> all = CheckDelays(cfg, kind, taus, false);
    ASSERT_EQ(all.size(), taus.size());
    size_t first_unstable = taus.size();
    for (size_t i = 0; i < taus.size(); ++i) {
      const DelayVerdict one = CheckDelay(cfg, kind, taus[i]);
      EXPECT_EQ(all[i].tau, one.tau) << i;
      EXPECT_EQ(all[i].stable, one.stable) << i;
      EXPECT_EQ(all[i].diverged, one.diverged) << i;
      EXPECT_EQ(all[i].peak_first, one.peak_first) << i;
      EXPECT_EQ(all[i].peak_last, one.peak_last) << i;
      if (!one.stable && first_unstable == taus.size()) first_unstable = i;
    }
    const std::vector<DelayVerdict> cut = CheckDelays(cfg, kind, taus, true);
    EXPECT_EQ(cut.size(), std::min(first_unstable + 1, taus.size()));
    // The full search's scan: the sequential loop up to its first unstable delay.
    const TdmResult r = TimeDelayMargin(cfg, kind);
    const double step = cfg.tdm.scan_step;
    std::vector<DelayVerdict> sequential;
    for (int k = 0; k * step <= cfg.tdm.max_delay + 1e-9; ++k) {
      sequential.push_back(CheckDelay(cfg, kind, DelayGrid(step, k + 1).back()));
      if (!sequential.back().stable) break;
    }
    ASSERT_GE(r.tried.size(), sequential.size());
    for (size_t i = 0; i < sequential.size(); ++i) {
      EXPECT_EQ(r.tried[i].tau, sequential[i].tau) << i;
      EXPECT_EQ(r.tried[i].peak_last, sequential[i].peak_last) << i;
      EXPECT_EQ(r.tried[i].stable, sequential[i].stable) << i;
    }
    if (!r.at_least) {
      EXPECT_FALSE(r.tried[sequential.size() - 1].stable);
    }
  }
}

// A generation's margin checks share the lanes across individuals, round by round; each case's
// result is its own search's, verdict for verdict and in its order: cases that pass, that fail
// after a bisection, that fail at a delay of their own, with 1 and 2 threads, and the fallbacks
// (cases with different horizons; a single case).
TEST(CheckDelayMargins, EachCaseGetsItsOwnSearchBitForBit) {
  const std::uint64_t fallbacks = BatchFallbacks();
  std::vector<CaseConfig> cases;
  for (const std::string g : {"1e-6", "4e-6", "1e-5", "3e-7", "2e-5"})
    cases.push_back(PaperCase({"mrac.gamma=[" + g + "," + g + "," + g + "]"}));
  cases.push_back(PaperCase({"mrac.gamma=[4e-6,4e-6,4e-6]", "mrac.sigma_theta=0.01"}));
  cases.push_back(PaperCase({"plant.Ma=10"}));         // unstable without delay
  for (CaseConfig& c : cases) c.tdm.scan_step = 0.05;  // the tuner's screen
  const double required = cases[0].tdm.required;
  std::vector<TdmCheck> one;
  int passed = 0, bisected = 0;
  for (const CaseConfig& c : cases) {
    one.push_back(CheckDelayMargin(c, ControllerKind::kMrac, required));
    passed += one.back().satisfied;
    bisected += !one.back().satisfied && one.back().margin_s > 0.0;
  }
  EXPECT_GE(passed, 1);                    // a mix of outcomes, or the comparison shows little
  EXPECT_GE(bisected, 2);                  // the default MRAC (0.264 s) and the version-1 sigma
  EXPECT_EQ(one.back().tried.size(), 1u);  // fails at tau = 0: margin 0, no bisection
  EXPECT_EQ(one.back().margin_s, 0.0);
  for (int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    const std::vector<TdmCheck> all = oneapi::tbb::task_arena(threads).execute(
        [&] { return CheckDelayMargins(cases, ControllerKind::kMrac, required); });
    ASSERT_EQ(all.size(), cases.size());
    for (size_t i = 0; i < cases.size(); ++i) {
      SCOPED_TRACE(i);
      EXPECT_EQ(all[i].satisfied, one[i].satisfied);
      EXPECT_EQ(all[i].required, one[i].required);
      EXPECT_EQ(all[i].margin_s, one[i].margin_s);
      ExpectSameVerdicts(all[i].tried, one[i].tried);
    }
  }
  // Different horizons cannot share kernels: each case searched on its own, the same results.
  std::vector<CaseConfig> mixed = {cases[0], cases[1]};
  mixed[1].tdm.horizon = 40;
  mixed[1].tdm.first_window = {10, 20};
  mixed[1].tdm.last_window = {30, 40};
  const std::vector<TdmCheck> m = CheckDelayMargins(mixed, ControllerKind::kMrac, required);
  ASSERT_EQ(m.size(), 2u);
  ExpectSameVerdicts(m[0].tried, one[0].tried);
  ExpectSameVerdicts(m[1].tried, CheckDelayMargin(mixed[1], ControllerKind::kMrac, required).tried);
  ExpectSameVerdicts(CheckDelayMargins({cases[0]}, ControllerKind::kMrac, required)[0].tried,
                     one[0].tried);
  EXPECT_EQ(BatchFallbacks(), fallbacks);  // the batched path did the work
  EXPECT_TRUE(CheckDelayMargins({}, ControllerKind::kMrac, required).empty());
  EXPECT_THROW(CheckDelayMargins(cases, ControllerKind::kMrac, -1.0), std::invalid_argument);
}

// The full searches of several cases at once (the Pareto generation's) likewise, over every
// registered controller at its default gains and at a second set.
TEST(TimeDelayMargins, EachCaseGetsItsOwnSearchBitForBit) {
  const std::uint64_t fallbacks = BatchFallbacks();
  int at_least = 0, at_zero = 0, bisected = 0;
  for (ControllerKind kind : AllControllers()) {
    SCOPED_TRACE(Name(kind));
    std::vector<CaseConfig> cases = {PaperCase({"tdm.max_delay=0.6"}),
                                     PaperCase({"tdm.max_delay=0.6", "plant.lambda=0.5"}),
                                     PaperCase({"tdm.max_delay=0.6", "plant.Ma=10"})};
    std::vector<TdmResult> one;
    for (const CaseConfig& c : cases) {
      one.push_back(TimeDelayMargin(c, kind));
      at_least += one.back().at_least;
      at_zero += !one.back().at_least && one.back().margin_s == 0.0;
      bisected += !one.back().at_least && one.back().margin_s > 0.0;
    }
    for (int threads : {1, 2}) {
      const std::vector<TdmResult> all =
          oneapi::tbb::task_arena(threads).execute([&] { return TimeDelayMargins(cases, kind); });
      ASSERT_EQ(all.size(), cases.size());
      for (size_t i = 0; i < cases.size(); ++i) {
        EXPECT_EQ(all[i].margin_s, one[i].margin_s) << i;
        EXPECT_EQ(all[i].at_least, one[i].at_least) << i;
        ExpectSameVerdicts(all[i].tried, one[i].tried);
      }
    }
  }
  EXPECT_GE(at_least, 1);  // the baseline beyond the 0.6 s cap
  EXPECT_GE(at_zero, 1);   // the unstable airframe
  EXPECT_GE(bisected, 1);
  EXPECT_EQ(BatchFallbacks(), fallbacks);
}

// One verdict by hand: the peaks of the two windows, read off a recorded run.
TEST(CheckDelay, VerdictReadsTheTwoWindows) {
  const CaseConfig cfg = PaperCase();
  const DelayVerdict v0 = CheckDelay(cfg, ControllerKind::kBaseline, 0.0);
  EXPECT_TRUE(v0.stable);
  EXPECT_FALSE(v0.diverged);
  EXPECT_LE(v0.peak_last, v0.peak_first);
  const DelayVerdict v = CheckDelay(cfg, ControllerKind::kBaseline, 1.19);
  EXPECT_FALSE(v.stable);
  EXPECT_FALSE(v.diverged);  // just past the margin: growing slowly, not yet 50 g
  EXPECT_GT(v.peak_last, v.peak_first);
  // The same peaks from the trajectory: [20, 30) and [50, 60] s.
  const ClosedLoop loop(cfg, ControllerKind::kBaseline, MarginPlant(cfg), 1.19);
  const SimulationResult run = Simulate(loop, cfg, cfg.command, cfg.tdm.horizon, Record::kNz);
  ASSERT_TRUE(run.ok());
  ASSERT_EQ(run.traj.nz.size(), 60001u);
  double first = 0, last = 0;
  for (size_t i = 0; i < run.traj.nz.size(); ++i) {
    if (i >= 20000 && i < 30000) first = std::max(first, std::abs(run.traj.nz[i]));
    if (i >= 50000) last = std::max(last, std::abs(run.traj.nz[i]));
  }
  EXPECT_EQ(v.peak_first, first);
  EXPECT_EQ(v.peak_last, last);
}

}  // namespace
}  // namespace adaptune
