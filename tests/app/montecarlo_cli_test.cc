// The montecarlo and worstcase subcommands end to end.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::PaperConfigPath;
using testing::ReadText;
using testing::RunArgv;
using testing::TempDir;

namespace fs = std::filesystem;

// A short step (10 s after it) keeps the runs cheap; the dispersion is the config's own.
std::vector<std::string> Case() {
  return {"--config", PaperConfigPath(), "--set", "map.after_step=10"};
}

std::vector<std::string> Join(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(MontecarloCli, OneAndTwoThreadsWriteTheSameSamplesCsv) {
  TempDir dir("mc-threads");
  const std::string out = dir / "mc";
  const auto args =
      Join(Join({"montecarlo"}, Case()), {"--controllers", "baseline,mrac,l1", "--samples", "16",
                                          "--seed", "3", "--no-plot", "--quiet", "--out", out});
  const auto r1 = RunArgv(Join(args, {"--threads", "1"}));
  ASSERT_EQ(r1.exit_code, 0) << r1.output;
  const std::string csv1 = ReadText(out + "/samples.csv");
  const Json s1 = ReadJsonFile(out + "/summary.json");
  const auto r2 = RunArgv(Join(args, {"--threads", "2"}));
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  const std::string csv2 = ReadText(out + "/samples.csv");
  EXPECT_EQ(csv1, csv2);
  // 16 rows in sample order after the header; each row has the rerun command.
  std::istringstream lines(csv1);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.rfind("sample,plant.Ma,plant.Mq,", 0), 0u) << line;
  for (int k = 0; k < 16; ++k) {
    ASSERT_TRUE(std::getline(lines, line));
    EXPECT_EQ(line.rfind(std::to_string(k) + ",", 0), 0u) << line;
    EXPECT_NE(line.find(",ok,,adaptune simulate --config "), std::string::npos) << line;
  }
  // summary.json: counts, fractions and intervals per controller and level, from the rows.
  const Json s2 = ReadJsonFile(out + "/summary.json");
  EXPECT_EQ(s1.at("controllers"), s2.at("controllers"));
  EXPECT_EQ(s2.at("format"), "adaptune-montecarlo-1");
  EXPECT_TRUE(s2.contains("version"));
  EXPECT_EQ(s2.at("provenance").at("config").at("map").at("after_step"), 10.0);
  for (const char* k : {"baseline", "mrac", "l1"}) {
    const Json& lv = s2.at("controllers").at(k).at("levels");
    long total = 0;
    for (const char* l : {"level_1", "level_2", "level_3", "worse"}) {
      const Json& e = lv.at(l);
      total += e.at("count").get<long>();
      EXPECT_DOUBLE_EQ(e.at("fraction").get<double>(), e.at("count").get<double>() / 16.0);
      EXPECT_LE(e.at("ci95")[0].get<double>(), e.at("fraction").get<double>());
      EXPECT_GE(e.at("ci95")[1].get<double>(), e.at("fraction").get<double>());
    }
    EXPECT_EQ(total, 16);
    EXPECT_EQ(s2.at("controllers").at(k).at("worst").at("overshoot").size(), 10u);
  }
  // Rerunning one sample alone (its rerun_sample command) gives its row again.
  const Json& w = s2.at("controllers").at("mrac").at("worst").at("overshoot")[0];
  const long k = w.at("sample").get<long>();
  const std::string one = dir / "one";
  const auto r3 =
      RunArgv(Join(Join({"montecarlo"}, Case()),
                   {"--controllers", "baseline,mrac,l1", "--samples", "16", "--seed", "3", "--only",
                    std::to_string(k), "--no-plot", "--quiet", "--out", one}));
  ASSERT_EQ(r3.exit_code, 0) << r3.output;
  std::istringstream again(ReadText(one + "/samples.csv"));
  std::getline(again, line);
  std::getline(again, line);
  std::istringstream all(csv1);
  std::string row;
  for (int i = 0; i <= k + 1; ++i) std::getline(all, row);
  // The same numbers; only the config path of the rerun command differs.
  EXPECT_EQ(line.substr(0, line.find("adaptune simulate")),
            row.substr(0, row.find("adaptune simulate")));
}

TEST(MontecarloCli, FiguresAreWritten) {
  TempDir dir("mc-figs");
  const std::string out = dir / "mc";
  const auto r =
      RunArgv(Join(Join({"montecarlo"}, Case()),
                   {"--controllers", "baseline,l1", "--samples", "12", "--quiet", "--out", out}));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"levels.png", "levels.svg", "scatter_baseline.png", "scatter_l1.svg"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_NE(r.output.find("level fractions in %"), std::string::npos) << r.output;
}

TEST(MontecarloCli, BadInputExitsTwoNamingTheFieldAndWritesNothing) {
  TempDir dir("mc-bad");
  struct Case {
    std::vector<std::string> args;
    std::string field;
  };
  const std::string out = dir / "never";
  for (const Case& c : std::vector<Case>{
           {{"--set", "montecarlo.parameters[0].distribution=gauss"},
            "montecarlo.parameters[0].distribution"},
           {{"--set", "montecarlo.parameters[1].path=plant.Mqq"}, "montecarlo.parameters[1].path"},
           {{"--set", "montecarlo.parameters[4].min=-1"}, "montecarlo.parameters[4].min"},
           {{"--set", "montecarlo.parameters[0].sigma=0"}, "montecarlo.parameters[0].sigma"},
           {{"--set", "montecarlo.samples=0"}, "montecarlo.samples"},
           {{"--controllers", "mrac,desired"}, "--controllers"},
           {{"--only", "20", "--samples", "10"}, "--only"}}) {
    const auto r = RunArgv(Join(Join({"montecarlo", "--config", PaperConfigPath()}, c.args),
                                {"--quiet", "--no-plot", "--out", out}));
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.field), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.field;
  }
  const auto w = RunArgv({"worstcase", "--config", PaperConfigPath(), "--controller", "mrac",
                          "--objective", "peak", "--quiet", "--out", out});
  EXPECT_EQ(w.exit_code, 2) << w.output;
  EXPECT_NE(w.output.find("--objective"), std::string::npos) << w.output;
  EXPECT_FALSE(fs::exists(out));
}

TEST(WorstCaseCli, WritesTheWorstPointAndItsComparisons) {
  TempDir dir("wc");
  const std::string out = dir / "wc";
  const auto r = RunArgv(Join(
      Join({"worstcase"}, Case()),
      {"--set",
       R"(montecarlo.parameters=[{"path": "plant.lambda", "distribution": "loguniform", "min":)"
       R"( 0.5, "max": 2.0}, {"path": "input.tau", "distribution": "uniform", "min": 0, "max":)"
       R"( 0.05}])",
       "--set", "montecarlo.worst_case.population=8", "--set",
       "montecarlo.worst_case.max_generations=3", "--set",
       "montecarlo.worst_case.polish_evaluations=10", "--controller", "l1", "--samples", "10",
       "--grid-points", "3", "--no-plot", "--quiet", "--out", out}));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(out + "/worstcase.json");
  EXPECT_EQ(j.at("format"), "adaptune-worstcase-1");
  EXPECT_EQ(j.at("grid").at("cells"), 9);
  EXPECT_EQ(j.at("montecarlo").at("samples"), 10);
  EXPECT_TRUE(j.at("comparison").contains("grid"));
  EXPECT_TRUE(j.at("comparison").contains("montecarlo"));
  EXPECT_NE(j.at("worst").at("rerun").get<std::string>().find("--controller l1"),
            std::string::npos);
  EXPECT_TRUE(fs::exists(out + "/search.csv"));
}

}  // namespace
}  // namespace adaptune
