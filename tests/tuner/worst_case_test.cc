#include "adaptune/tuner/worst_case.h"

#include <gtest/gtest.h>

#include <cstring>

#include "adaptune/src/lanes.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "tests/test_util.h"

namespace adaptune::tuner {
namespace {

using testing::PaperCase;

// The paper case reduced to the map's Ma x Mq box (truncated normals over [-1, 0.5] x
// [-1.5, 0], the grid malpha_mq's box) and a small search: the search must find an overshoot at
// least as large as the worst cell of a 5 x 5 grid over the same box, for every paper controller.
TEST(WorstCaseSearch, FindsAtLeastTheWorstGridCellOfTheSameBox) {
  const CaseConfig cfg = PaperCase(
      {R"(montecarlo.parameters=[{"path": "plant.Ma", "distribution": "normal", "mean": -0.484,)"
       R"( "sigma": 0.25, "truncation": [-1.0, 0.5]}, {"path": "plant.Mq", "distribution":)"
       R"( "normal", "mean": -0.654, "sigma": 0.25, "truncation": [-1.5, 0.0]}])",
       "montecarlo.worst_case.population=12", "montecarlo.worst_case.max_generations=5",
       "montecarlo.worst_case.polish_evaluations=30", "map.after_step=15"});
  const MapParams map = ReadMapParams(cfg);
  const MonteCarloParams mc = ReadMonteCarloParams(cfg);
  const WorstCaseOptions wo = ReadWorstCaseOptions(mc);
  const auto grid = BoxGrid(mc, 5, wo.max_grid_cells, "grid");
  ASSERT_EQ(grid.size(), 25u);
  EXPECT_EQ(grid.front(), (std::vector<double>{-1.0, -1.5}));
  EXPECT_EQ(grid.back(), (std::vector<double>{0.5, 0.0}));
  for (ControllerKind k : {ControllerKind::kBaseline, ControllerKind::kMrac, ControllerKind::kL1}) {
    const auto rows = EvaluatePoints(cfg, map, mc, {k}, grid);
    double worst_grid = -1.0;
    for (const auto& r : rows) {
      ASSERT_TRUE(r.ok()) << r.point.error;
      worst_grid = std::max(worst_grid, ObjectiveValue(Objective::kOvershoot, r.outcomes[0], map));
    }
    const WorstCaseResult w =
        SearchWorstCase(cfg, map, mc, k, Objective::kOvershoot, wo, /*threads=*/2);
    EXPECT_GE(w.objective, worst_grid) << Name(k);
    EXPECT_LE(w.evaluations, 12L * 6 + 30 + 1 + 1);
    // The worst point lies in the box and reproduces: the same search with 1 thread.
    EXPECT_GE(w.worst.point.values[0], -1.0);
    EXPECT_LE(w.worst.point.values[0], 0.5);
    EXPECT_GE(w.worst.point.values[1], -1.5);
    EXPECT_LE(w.worst.point.values[1], 0.0);
    if (k == ControllerKind::kMrac) {
      const WorstCaseResult w1 = SearchWorstCase(cfg, map, mc, k, Objective::kOvershoot, wo, 1);
      EXPECT_EQ(w1.worst.point.values, w.worst.point.values);
      EXPECT_EQ(w1.objective, w.objective);
    }
  }
}

// Bit for bit, NaN included (the extras' J is NaN without the tuning command).
void ExpectSameBits(const std::vector<FitnessValue>& a, const std::vector<FitnessValue>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].J, b[i].J) << i;
    EXPECT_EQ(a[i].violation, b[i].violation) << i;
    EXPECT_EQ(a[i].error, b[i].error) << i;
    ASSERT_EQ(a[i].extras.size(), b[i].extras.size()) << i;
    EXPECT_EQ(std::memcmp(a[i].extras.data(), b[i].extras.data(), a[i].extras.size() * 8), 0) << i;
  }
}

// The search's generations are evaluated in chunks of lanes (BatchFitness): every point scores
// exactly what Fitness gives it alone.
TEST(WorstCaseProblem, BatchFitnessIsFitnessBitForBit) {
  const std::uint64_t fallbacks = BatchFallbacks();
  const CaseConfig cfg = PaperCase(
      {R"(montecarlo.parameters=[{"path": "plant.Ma", "distribution": "normal", "mean": -0.484,)"
       R"( "sigma": 0.25, "truncation": [-1.0, 0.5]}, {"path": "input.tau", "distribution":)"
       R"( "uniform", "min": 0.0, "max": 0.05}])",
       "map.after_step=10"});
  const MapParams map = ReadMapParams(cfg);
  const MonteCarloParams mc = ReadMonteCarloParams(cfg);
  const WorstCaseProblem p(cfg, map, mc, ControllerKind::kMrac, Objective::kOvershoot);
  ASSERT_TRUE(p.HasBatchFitness());
  std::vector<Genes> points = {{0.0, 0.0}, {1.0, 1.0}, {0.5, 0.2}, {0.9, 0.7}, {0.1, 0.95}};
  // More points than one kernel's lanes (8 with AVX-512), so that they go in several chunks.
  for (int k = 0; points.size() <= static_cast<size_t>(BestBatchWidth()); ++k)
    points.push_back({0.05 + 0.1 * k, 0.85 - 0.1 * k});
  std::vector<FitnessValue> one;
  for (const Genes& x : points) one.push_back(SafeFitness(p, x));
  ExpectSameBits(p.BatchFitness(points), one);
  for (int threads : {1, 2}) ExpectSameBits(BatchEvaluator(threads)(p, points), one);
  EXPECT_EQ(BatchFallbacks(), fallbacks);
}

TEST(WorstCaseSearch, OptionsNameTheField) {
  auto err = [](const std::string& set) {
    try {
      ReadWorstCaseOptions(ReadMonteCarloParams(PaperCase({set})));
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("montecarlo.worst_case.algorithm=direct").find("montecarlo.worst_case.algorithm"),
            std::string::npos);
  EXPECT_NE(err("montecarlo.worst_case.grid_points=1").find("montecarlo.worst_case.grid_points"),
            std::string::npos);
  EXPECT_NE(err("montecarlo.worst_case.popsize=3").find("montecarlo.worst_case.popsize"),
            std::string::npos);
  EXPECT_EQ(err("montecarlo.worst_case.grid_points=4"), "");
}

}  // namespace
}  // namespace adaptune::tuner
