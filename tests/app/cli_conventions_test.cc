// The conventions every subcommand follows (README "CLI conventions"): --plot/--no-plot and
// --quiet accepted, typed flags, required flags marked, the exit codes in --help, "format",
// "version" and timing.wall_time_s in every result file, exit 3 when tune finds no verified
// feasible point, and figures skipped (exit 0, data written) when gnuplot is not on PATH. The
// subcommands are read from `adaptune --help`, so that one added later is covered too.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::PaperConfigPath;
using testing::RunArgv;
using testing::TempDir;

// The subcommand names of `adaptune --help`: the lines under "Subcommands:".
std::vector<std::string> Subcommands() {
  const auto r = RunArgv({"--help"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> names;
  std::istringstream in(r.output);
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("Subcommands:", 0) == 0) {
      inside = true;
      continue;
    }
    if (!inside || line.size() < 3 || line[0] != ' ' || line[2] == ' ') continue;
    std::istringstream words(line);
    std::string name;
    words >> name;
    names.push_back(name);
  }
  return names;
}

std::string Help(const std::string& sub) {
  const auto r = RunArgv({sub, "--help"});
  EXPECT_EQ(r.exit_code, 0) << sub << ": " << r.output;
  return r.output;
}

bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(CliConventions, HelpListsTheSubcommands) {
  const auto subs = Subcommands();
  EXPECT_GE(subs.size(), 14u);
  for (const char* s : {"simulate", "tune", "map", "frf", "hq", "pareto", "reproduce", "report"})
    EXPECT_NE(std::find(subs.begin(), subs.end(), s), subs.end()) << s;
}

TEST(CliConventions, EverySubcommandListsPlotNoPlotQuietAndTheExitCodes) {
  for (const auto& sub : Subcommands()) {
    SCOPED_TRACE(sub);
    const std::string h = Help(sub);
    EXPECT_TRUE(Has(h, "--quiet")) << h;
    EXPECT_TRUE(Has(h, "--plot,--no-plot")) << h;
    EXPECT_TRUE(Has(h, "Exit codes: 0 ok; 1 internal or runtime error; 2 bad input")) << h;
    EXPECT_TRUE(Has(h, "3 no feasible point")) << h;
    // Every --out is typed DIR and marked REQUIRED (tune and pareto: unless --resume).
    if (Has(h, "--out ")) {
      EXPECT_TRUE(Has(h, "--out DIR")) << h;
      EXPECT_TRUE(Has(h, "--out DIR REQUIRED") || Has(h, "REQUIRED unless --resume")) << h;
    }
    if (Has(h, "--config ")) {
      EXPECT_TRUE(Has(h, "--config FILE=")) << h;
    }
    // Every flag that takes a value names what it takes: no bare TEXT.
    EXPECT_FALSE(Has(h, " TEXT")) << h;
  }
}

// The flags are parsed, not only listed: with them, the run gets as far as reading the (missing)
// config file or input directory, and fails there with exit 2, not on a flag.
TEST(CliConventions, EverySubcommandAcceptsNoPlotAndQuiet) {
  TempDir tmp("conventions");
  const std::string missing = tmp / "no-such-file.json";
  for (const auto& sub : Subcommands()) {
    SCOPED_TRACE(sub);
    const std::string h = Help(sub);
    std::vector<std::string> args{sub, "--quiet", "--no-plot"};
    if (Has(h, "--config ")) args.insert(args.end(), {"--config", missing});
    if (Has(h, "--out ")) args.insert(args.end(), {"--out", tmp / (sub + "-out")});
    if (Has(h, "--in ")) args.insert(args.end(), {"--in", tmp / "no-such-dir"});
    const auto r = RunArgv(args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_FALSE(Has(r.output, "not expected")) << r.output;
    EXPECT_FALSE(Has(r.output, "--quiet")) << r.output;
    EXPECT_FALSE(Has(r.output, "--no-plot")) << r.output;
    EXPECT_FALSE(fs::exists(tmp / (sub + "-out"))) << "bad input wrote " << sub << "-out";
  }
}

TEST(CliConventions, TuneFlagsAreTypedWithTheirDefaults) {
  // The defaults shown are the default case's: from the build tree, configs/paper.json of the
  // working directory (the checkout's root here).
  const auto r = RunArgv({"tune", "--help"}, fs::path(ADAPTUNE_CONFIG_DIR).parent_path().string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string& h = r.output;
  EXPECT_TRUE(Has(h, "--crossover {sbx,scattered,heuristic}=heuristic")) << h;
  EXPECT_TRUE(Has(h, "--population INT=50")) << h;
  EXPECT_TRUE(Has(h, "--function-tolerance FLOAT=1e-06")) << h;
  EXPECT_TRUE(Has(h, "--initial-from-config BOOLEAN=true")) << h;
}

// Version, format and timing: one place, the same keys, in every result file.
void ExpectStamped(const std::string& file, const std::string& format) {
  SCOPED_TRACE(file);
  ASSERT_TRUE(fs::exists(file));
  const Json j = ReadJsonFile(file);
  EXPECT_EQ(j.at("format"), format);
  EXPECT_EQ(j.at("version"), j.at("provenance").at("version"));
  ASSERT_TRUE(j.at("timing").at("wall_time_s").is_number());
  EXPECT_GE(j.at("timing").at("wall_time_s").get<double>(), 0.0);
  EXPECT_FALSE(j.contains("wall_time_s"));
  EXPECT_FALSE(j.contains("wall_s"));
}

TEST(CliConventions, EveryResultFileHasFormatVersionAndTiming) {
  TempDir tmp("stamped");
  const std::string cfg = PaperConfigPath();
  struct Run {
    std::vector<std::string> args;
    std::string file, format;
  };
  const std::vector<Run> runs = {
      {{"simulate", "--controller", "l1", "--every", "100"},
       "summary.json",
       "adaptune-simulate-summary-1"},
      {{"cost", "--controller", "mrac"}, "cost.json", "adaptune-cost-1"},
      {{"tdm", "--controller", "l1", "--check"}, "tdm.json", "adaptune-tdm-1"},
      {{"margins", "--controller", "baseline"}, "margins.json", "adaptune-margins-1"},
      {{"l1cond"}, "l1cond.json", "adaptune-l1cond-1"},
      {{"equivalence", "--horizon", "5"}, "equivalence.json", "adaptune-equivalence-1"},
      {{"hq", "--controllers", "baseline", "--threads", "1"}, "hq.json", "adaptune-hq-1"},
      {{"map", "--controllers", "mrac", "--axis", "plant.Ma=-2:0:2", "--threads", "1"},
       "map.json",
       "adaptune-map-1"},
      {{"tune", "--controller", "mrac", "--population", "4", "--max-generations", "1", "--threads",
        "1"},
       "result.json",
       "adaptune-tune-result-1"},
  };
  for (const auto& run : runs) {
    const std::string out = tmp / run.args[0];
    std::vector<std::string> args = run.args;
    args.insert(args.end(), {"--config", cfg, "--no-plot", "--quiet", "--out", out});
    const auto r = RunArgv(args);
    EXPECT_TRUE(r.exit_code == 0 || (run.args[0] == "tune" && r.exit_code == 3)) << r.output;
    ExpectStamped(fs::path(out) / run.file, run.format);
  }
}

// MATLAB's ga returns exitflag -2 when no feasible point is found: tune exits 3, with its files.
TEST(CliConventions, TuneWithAnImpossibleMarginExits3) {
  TempDir tmp("infeasible");
  const std::string out = tmp / "tune";
  const auto r = RunArgv({"tune", "--config", PaperConfigPath(), "--controller", "mrac", "--set",
                          "tdm.required=3", "--population", "4", "--max-generations", "1",
                          "--threads", "1", "--quiet", "--out", out});
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_TRUE(Has(r.output, "FAILED verification")) << r.output;
  const Json res = ReadJsonFile(out + "/result.json");
  EXPECT_FALSE(res.at("verification").at("passed").get<bool>());
  EXPECT_TRUE(fs::exists(out + "/history.csv"));
  EXPECT_TRUE(fs::exists(out + "/tuned.json"));
}

// Without gnuplot on PATH, map writes every data file, warns, and exits 0 without figures.
TEST(CliConventions, MapWithoutGnuplotWritesItsDataAndExits0) {
  TempDir tmp("nognuplot");
  const std::string out = tmp / "map";
  const std::string empty_path = tmp / "bin";
  fs::create_directories(empty_path);
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ASSERT_EQ(setenv("PATH", empty_path.c_str(), 1), 0);
  const auto r = RunArgv({"map", "--config", PaperConfigPath(), "--controllers", "mrac", "--axis",
                          "plant.Ma=-2:0:2", "--axis", "plant.Mq=-2:-0.5:2", "--threads", "1",
                          "--quiet", "--out", out});
  setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(Has(r.output, "gnuplot is not on PATH: figures skipped")) << r.output;
  for (const char* f : {"map.json", "map.csv", "config.json"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  EXPECT_FALSE(fs::exists(fs::path(out) / "levels_mrac.png"));
  const Json j = ReadJsonFile(out + "/map.json");
  EXPECT_TRUE(j.at("figures").empty());
  EXPECT_EQ(j.at("controllers").at("mrac").at("level").size(), 4u);
}

// Overshoot is in percent wherever a file shows it (as on the console and in the figures).
TEST(CliConventions, MapOvershootIsInPercent) {
  TempDir tmp("percent");
  const std::string out = tmp / "map";
  const auto r =
      RunArgv({"map", "--config", PaperConfigPath(), "--controllers", "mrac", "--axis",
               "plant.Ma=-2:0:2", "--threads", "1", "--no-plot", "--quiet", "--out", out});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(out + "/map.json");
  // The desired loop's step overshoot is 4.58 % (docs/model.md section 3).
  EXPECT_NEAR(j.at("nominal").at("desired").at("overshoot_pct").get<double>(), 4.58, 0.01);
  const std::string csv = testing::ReadText(out + "/map.csv");
  EXPECT_TRUE(Has(csv.substr(0, csv.find('\n')), ",overshoot_pct,")) << csv;
}

}  // namespace
}  // namespace adaptune
