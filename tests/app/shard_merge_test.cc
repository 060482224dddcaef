// `map --shard I/N` and `adaptune merge`: merged shards give the unsharded map file for file;
// shards of another config, a missing or a repeated shard are refused; a shard spec is checked.
#include <filesystem>
#include <fstream>
#include <functional>

#include "adaptune/evaluators/robust_map.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::ReadText;
using testing::RunArgv;
using testing::TempDir;

TEST(Shard, RangesPartitionTheItems) {
  for (size_t n : {0u, 1u, 7u, 20u, 441u})
    for (size_t count : {1u, 2u, 3u, 8u, 25u}) {
      size_t next = 0;
      for (size_t i = 0; i < count; ++i) {
        const ShardRange r = ShardOf(n, i, count);
        EXPECT_EQ(r.begin, next) << n << " " << i << "/" << count;
        EXPECT_LE(r.begin, r.end);
        // Balanced: sizes differ by at most one.
        EXPECT_LE(r.end - r.begin, n / count + 1);
        EXPECT_GE(r.end - r.begin, n / count);
        next = r.end;
      }
      EXPECT_EQ(next, n);
    }
  EXPECT_EQ(ParseShardSpec("2/3", "--shard"), (std::pair<size_t, size_t>{2, 3}));
  for (const char* bad : {"3/3", "1", "-1/3", "a/3", "1/0", "1/", "/3", "1/3/4", "0/1000001"})
    EXPECT_THROW(ParseShardSpec(bad, "--shard"), ConfigError) << bad;
}

TEST(Shard, ExactJsonRoundTripsEveryField) {
  CellOutcome c;
  c.status = SimStatus::kDiverged;
  c.t_end = 12.345678901234567;
  c.metrics.diverged = true;
  c.metrics.overshoot = 0.1 + 0.2;  // not a short decimal
  c.metrics.rise80_s = -0.0;
  c.metrics.settle5_s = std::numeric_limits<double>::infinity();
  c.metrics.settle1_s = std::numeric_limits<double>::quiet_NaN();
  c.level = 4;
  CriterionOutcome k;
  k.criterion = HqCriterion::kCap;
  k.value = 1.0 / 3.0;
  k.verdict.level = 0;
  k.verdict.defined = 3;
  k.verdict.reason = "no fit";
  c.criterion = k;
  const Json j = Json::parse(ToExactJson(c).dump());  // through text, as a shard file
  const CellOutcome r = CellOutcomeFromExactJson(j, "x");
  EXPECT_EQ(r.status, c.status);
  EXPECT_EQ(r.t_end, c.t_end);
  EXPECT_TRUE(r.metrics.diverged);
  EXPECT_EQ(r.metrics.overshoot, c.metrics.overshoot);
  EXPECT_EQ(r.metrics.rise80_s, 0.0);
  EXPECT_TRUE(std::signbit(r.metrics.rise80_s));
  EXPECT_EQ(r.metrics.settle5_s, c.metrics.settle5_s);
  EXPECT_TRUE(std::isnan(r.metrics.settle1_s));
  EXPECT_EQ(r.level, 4);
  ASSERT_TRUE(r.criterion.has_value());
  EXPECT_EQ(r.criterion->criterion, HqCriterion::kCap);
  EXPECT_EQ(r.criterion->value, k.value);
  EXPECT_EQ(r.criterion->verdict.defined, 3);
  EXPECT_EQ(r.criterion->verdict.reason, "no fit");
  Json bad = j;
  bad["level"] = 7;
  EXPECT_THROW(CellOutcomeFromExactJson(bad, "x"), ConfigError);
  bad = j;
  bad.erase("overshoot");
  try {
    CellOutcomeFromExactJson(bad, "cells[3]");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cells[3].overshoot"), std::string::npos) << e.what();
  }
}

// The files of a result directory, map.json or summary.json without its timing block (which says
// how the map was computed: the shards' time summed, how many shards).
std::vector<std::pair<std::string, std::string>> Files(const std::string& dir) {
  std::vector<std::pair<std::string, std::string>> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.starts_with(".")) continue;  // the output directory's lock file
    std::string text = ReadText(e.path().string());
    if (name == "map.json" || name == "summary.json") {
      Json j = Json::parse(text);
      EXPECT_TRUE(j.contains("timing"));
      j.erase("timing");
      text = j.dump();
    }
    files.push_back({name, text});
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(Shard, MergedShardsGiveTheUnshardedMap) {
  TempDir tmp("shard");
  const std::vector<std::string> common = {"map",
                                           "--config",
                                           testing::PaperConfigPath(),
                                           "--controllers",
                                           "baseline,mrac,l1",
                                           "--axis",
                                           "plant.Ma=-1:0.5:4",
                                           "--axis",
                                           "plant.Mq=-1.5:0:3",
                                           "--no-plot",
                                           "--quiet"};
  const std::string out = tmp / "map";
  auto args = common;
  args.insert(args.end(), {"--threads", "2", "--out", out});
  ASSERT_EQ(RunArgv(args).exit_code, 0);
  const auto unsharded = Files(out);
  fs::rename(out, tmp / "unsharded");
  // Shards 0/3, 1/3, 2/3 (4 cells each), one thread each, given to merge out of order; the
  // merged map written where the unsharded one was (its rerun line names its directory).
  std::vector<std::string> merge = {"merge", "--no-plot", "--quiet", "--out", out, "--in"};
  for (int i : {2, 0, 1}) {
    auto s = common;
    const std::string dir = tmp / ("s" + std::to_string(i));
    s.insert(s.end(), {"--shard", std::to_string(i) + "/3", "--threads", "1", "--out", dir});
    const auto r = RunArgv(s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_TRUE(fs::is_regular_file(dir + "/shard.json"));
    EXPECT_FALSE(fs::exists(dir + "/map.csv"));
    merge.push_back(dir);
  }
  const auto r = RunArgv(merge);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto merged = Files(out);
  ASSERT_EQ(merged.size(), unsharded.size());
  for (size_t i = 0; i < merged.size(); ++i) {
    EXPECT_EQ(merged[i].first, unsharded[i].first);
    EXPECT_EQ(merged[i].second, unsharded[i].second) << merged[i].first;
  }
  const Json timing = Json::parse(ReadText(out + "/map.json"))["timing"];
  EXPECT_EQ(timing["shards"], 3);
  EXPECT_EQ(timing["runs"], 12 * 3 + 3 + 1);
  EXPECT_EQ(timing["shard_runs"], 12 * 3 + 3 * (3 + 1));

  // A missing shard, a shard given twice, a shard of another config: exit 2, nothing written.
  const std::string bad_out = tmp / "bad";
  const auto refuse = [&](std::vector<std::string> in, const std::string& expect) {
    std::vector<std::string> a = {"merge", "--quiet", "--no-plot", "--out", bad_out, "--in"};
    a.insert(a.end(), in.begin(), in.end());
    const auto res = RunArgv(a);
    EXPECT_EQ(res.exit_code, 2) << res.output;
    EXPECT_NE(res.output.find(expect), std::string::npos) << res.output;
    EXPECT_FALSE(fs::exists(bad_out + "/map.json"));
  };
  refuse({tmp / "s0", tmp / "s1"}, "1 of 3 shards missing: 2");
  refuse({tmp / "s0", tmp / "s0", tmp / "s1", tmp / "s2"}, "shard 0 given twice");
  auto other = common;
  other.insert(other.end(), {"--set", "plant.Za=-0.7", "--shard", "1/3", "--out", tmp / "o1"});
  ASSERT_EQ(RunArgv(other).exit_code, 0);
  refuse({tmp / "s0", tmp / "o1", tmp / "s2"}, "differ in provenance.config.plant.Za");
  refuse({tmp / "unsharded"}, "not a `map --shard I/N` or `montecarlo --shard I/N` output");
  // Merged into one of its own shards: refused before anything is written there.
  {
    const std::string before = ReadText(tmp / "s1/shard.json");
    const auto res = RunArgv({"merge", "--quiet", "--no-plot", "--out", tmp / "s1/", "--in",
                              tmp / "s0", tmp / "s1", tmp / "s2"});
    EXPECT_EQ(res.exit_code, 2) << res.output;
    EXPECT_NE(res.output.find("--out: \"" + tmp / "s1/" + "\" is one of the --in shards"),
              std::string::npos)
        << res.output;
    EXPECT_FALSE(fs::exists(tmp / "s1/map.json"));
    EXPECT_EQ(ReadText(tmp / "s1/shard.json"), before);
  }
  // Damaged shard.json files, the same damage in every shard (so that they still agree with
  // each other): exit 2 naming the field, never an internal error.
  const auto damaged = [&](const std::string& tag, const std::function<void(Json*)>& edit) {
    std::vector<std::string> in;
    for (int i = 0; i < 3; ++i) {
      const std::string dir = tmp / (tag + std::to_string(i));
      fs::create_directories(dir);
      for (const auto& e : fs::directory_iterator(tmp / ("s" + std::to_string(i))))
        fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
      Json j = Json::parse(ReadText(dir + "/shard.json"));
      edit(&j);
      std::ofstream(dir + "/shard.json") << j.dump();
      in.push_back(dir);
    }
    return in;
  };
  refuse(damaged("c", [](Json* j) { (*j)["controllers"] = Json::array({1}); }),
         "shard.json.controllers[0]: expected a controller name");
  refuse(damaged("w", [](Json* j) { (*j)["timing"]["wall_time_s"] = "x"; }),
         "shard.json.timing.wall_time_s: expected a number");
  refuse(damaged("a", [](Json* j) { (*j)["axes"] = 3; }), "shard.json.axes: expected an array");
  // A re-run of one shard rewrites that shard only: the merge is the same again.
  auto again = common;
  again.insert(again.end(), {"--shard", "1/3", "--out", tmp / "s1"});
  ASSERT_EQ(RunArgv(again).exit_code, 0);
  fs::remove_all(out);
  ASSERT_EQ(RunArgv(merge).exit_code, 0);
  EXPECT_EQ(Files(out), unsharded);
  const auto bad_spec = RunArgv({"map", "--config", testing::PaperConfigPath(), "--shard", "3/3",
                                 "--out", tmp / "x", "--quiet"});
  EXPECT_EQ(bad_spec.exit_code, 2);
  EXPECT_NE(bad_spec.output.find("--shard"), std::string::npos) << bad_spec.output;
}

TEST(Shard, MergedMonteCarloShardsGiveTheUnshardedStudy) {
  TempDir tmp("mcshard");
  const std::vector<std::string> common = {"montecarlo",
                                           "--config",
                                           testing::PaperConfigPath(),
                                           "--controllers",
                                           "baseline,mrac,l1",
                                           "--samples",
                                           "20",
                                           "--no-plot",
                                           "--quiet"};
  const std::string out = tmp / "mc";
  auto args = common;
  args.insert(args.end(), {"--threads", "2", "--out", out});
  ASSERT_EQ(RunArgv(args).exit_code, 0);
  const auto unsharded = Files(out);
  fs::rename(out, tmp / "unsharded");
  std::vector<std::string> merge = {"merge", "--no-plot", "--quiet", "--out", out, "--in"};
  for (int i : {1, 2, 0}) {
    auto s = common;
    const std::string dir = tmp / ("s" + std::to_string(i));
    s.insert(s.end(), {"--shard", std::to_string(i) + "/3", "--threads", "1", "--out", dir});
    const auto r = RunArgv(s);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_FALSE(fs::exists(dir + "/summary.json"));
    merge.push_back(dir);
  }
  const auto r = RunArgv(merge);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto merged = Files(out);
  ASSERT_EQ(merged.size(), unsharded.size());
  for (size_t i = 0; i < merged.size(); ++i) {
    EXPECT_EQ(merged[i].first, unsharded[i].first);
    EXPECT_EQ(merged[i].second, unsharded[i].second) << merged[i].first;
  }
  EXPECT_EQ(Json::parse(ReadText(out + "/summary.json"))["timing"]["shards"], 3);
  // A shard of another seed, a map shard among Monte Carlo shards, --shard with --only: refused.
  const auto refuse = [&](std::vector<std::string> a, const std::string& expect) {
    const auto res = RunArgv(a);
    EXPECT_EQ(res.exit_code, 2) << res.output;
    EXPECT_NE(res.output.find(expect), std::string::npos) << res.output;
  };
  auto other = common;
  other.insert(other.end(), {"--seed", "7", "--shard", "1/3", "--out", tmp / "o1"});
  ASSERT_EQ(RunArgv(other).exit_code, 0);
  refuse({"merge", "--quiet", "--out", tmp / "bad", "--in", tmp / "s0", tmp / "o1", tmp / "s2"},
         "differ in seed");
  ASSERT_EQ(RunArgv({"map", "--config", testing::PaperConfigPath(), "--axis", "plant.Ma=-1,0",
                     "--shard", "1/3", "--no-plot", "--quiet", "--out", tmp / "m1"})
                .exit_code,
            0);
  refuse({"merge", "--quiet", "--out", tmp / "bad", "--in", tmp / "s0", tmp / "m1", tmp / "s2"},
         "adaptune.map-shard");
  EXPECT_FALSE(fs::exists(tmp / "bad/summary.json"));
  auto both = common;
  both.insert(both.end(), {"--only", "3", "--shard", "0/2", "--out", tmp / "x"});
  refuse(both, "--shard");
}

}  // namespace
}  // namespace adaptune
