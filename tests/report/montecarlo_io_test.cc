#include "adaptune/report/montecarlo_io.h"

#include <gtest/gtest.h>

#include <numeric>

#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperCase;

// samples.csv holds every number exactly: its rows read back bit for bit, and the summary of
// two halves read back and joined is the summary of the whole run (what a merge of shards does).
TEST(MontecarloFiles, SamplesCsvReadsBackExactlyAndHalvesGiveTheSameSummary) {
  for (bool tuning : {false, true}) {
    const CaseConfig cfg = PaperCase(
        {R"(montecarlo.parameters=[{"path": "plant.lambda", "distribution": "loguniform", "min":)"
         R"( 0.5, "max": 2.0}, {"path": "input.tau", "distribution": "uniform", "min": 0,)"
         R"( "max": 0.05}, {"path": "plant.pitch_break", "distribution": "bernoulli", "p": 0.5}])",
         "map.after_step=10", "sim.horizon=12"});
    const MapParams map = ReadMapParams(cfg);
    MonteCarloParams mc = ReadMonteCarloParams(cfg);
    mc.tuning_command = tuning;
    const std::vector<ControllerKind> ks = {ControllerKind::kBaseline, ControllerKind::kL1};
    const long n = tuning ? 4 : 8;
    std::vector<std::uint64_t> idx(n);
    std::iota(idx.begin(), idx.end(), std::uint64_t{0});
    std::vector<DispersedResult> rows = EvaluateSamples(cfg, map, mc, ks, 9, idx);
    // An inadmissible sample as the case would report it.
    rows[1].outcomes.clear();
    rows[1].point.error = "plant.Me: a message, with a comma and \"quotes\"";
    const MonteCarloRun run{cfg, map, mc, ks, 9, n, "/results/config.json"};
    const std::string csv = SamplesCsv(run, rows);
    const std::vector<DispersedResult> back = ParseSamplesCsv(run, csv, "samples.csv");
    ASSERT_EQ(back.size(), rows.size());
    EXPECT_EQ(SamplesCsv(run, back), csv);
    EXPECT_EQ(back[1].point.error, rows[1].point.error);
    for (size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(back[i].index, rows[i].index);
      EXPECT_EQ(back[i].point.values, rows[i].point.values);
      EXPECT_EQ(back[i].point.overrides, rows[i].point.overrides);
      for (size_t c = 0; c < back[i].outcomes.size(); ++c) {
        EXPECT_EQ(back[i].outcomes[c].step.metrics.overshoot,
                  rows[i].outcomes[c].step.metrics.overshoot);
        EXPECT_EQ(back[i].outcomes[c].step.t_end, rows[i].outcomes[c].step.t_end);
        EXPECT_EQ(back[i].outcomes[c].J, rows[i].outcomes[c].J);
      }
    }
    const std::vector<DispersedResult> first(rows.begin(), rows.begin() + n / 2),
        second(rows.begin() + n / 2, rows.end());
    std::vector<DispersedResult> joined = ParseSamplesCsv(run, SamplesCsv(run, first), "a");
    const auto b = ParseSamplesCsv(run, SamplesCsv(run, second), "b");
    joined.insert(joined.end(), b.begin(), b.end());
    Json whole = SummaryJson(run, rows), merged = SummaryJson(run, joined);
    EXPECT_EQ(merged.at("controllers"), whole.at("controllers"));
    EXPECT_EQ(merged.at("inadmissible"), whole.at("inadmissible"));
    EXPECT_EQ(merged.at("controllers").at("l1").at("samples"), n - 1);
  }
}

TEST(MontecarloFiles, AForeignSamplesCsvIsRefusedByName) {
  const CaseConfig cfg = PaperCase();
  const MapParams map = ReadMapParams(cfg);
  const MonteCarloParams mc = ReadMonteCarloParams(cfg);
  const MonteCarloRun run{cfg, map, mc, {ControllerKind::kBaseline}, 1, 10, "config.json"};
  try {
    ParseSamplesCsv(run, "sample,plant.Ma\n0,1\n", "shard_3/samples.csv");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("shard_3/samples.csv"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("header"), std::string::npos) << e.what();
  }
  const std::string header = SamplesCsv(run, {});
  try {
    ParseSamplesCsv(run, header + "0,1,2\n", "s.csv");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("s.csv line 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace adaptune
