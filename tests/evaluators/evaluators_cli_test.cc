// The evaluator subcommands run as a user runs them: the built binary, its exit code, its
// message and what it leaves under --out.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/test_util.h"

namespace {

using adaptune::testing::ReadText;
using adaptune::testing::RunShell;

namespace fs = std::filesystem;

struct RunResult {
  int exit_code = -1;
  std::string err;
  std::string out;
};

// One scratch directory per test process, removed when the process ends.
fs::path Scratch() {
  struct Dir {
    fs::path path;
    Dir()
        : path(fs::temp_directory_path() /
               ("adaptune_evaluators_cli_" + std::to_string(::getpid()))) {
      fs::remove_all(path);
      fs::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  };
  static const Dir dir;
  return dir.path;
}

RunResult RunAdaptune(const std::string& args) {
  static int counter = 0;
  const fs::path so = Scratch() / ("stdout" + std::to_string(counter) + ".txt");
  const fs::path se = Scratch() / ("stderr" + std::to_string(counter++) + ".txt");
  RunResult r;
  r.exit_code = RunShell(args + " --config " + ADAPTUNE_CONFIG_DIR + "/paper.json >" + so.string() +
                         " 2>" + se.string());
  r.out = ReadText(so);
  r.err = ReadText(se);
  return r;
}

struct BadInput {
  std::string args;   // without --out and --config
  std::string field;  // the message must name it
};

// Every bad input: exit 2, one message naming the field, nothing created under --out.
TEST(EvaluatorsCli, BadInputsExitTwoNameTheFieldAndWriteNothing) {
  const std::vector<BadInput> cases = {
      {"tdm --controller fast", "--controller"},
      {"tdm --controller mrac --set tdm.scan_step=-0.05", "tdm.scan_step"},
      {"tdm --controller mrac --set tdm.resolution=0.1", "tdm.resolution"},
      {"tdm --controller mrac --check --required 5", "--required"},
      {"tdm --controller mrac --check --required -1", "--required"},
      {"tdm --controller mrac --required 0.2", "--required"},
      {"tdm --controller l1 --set l1.k=-5", "l1.k"},
      {"cost --controller none", "--controller"},
      {"cost --controller mrac --set cost.w_inf=-1", "cost.w_inf"},
      {"cost --controller mrac --set no.such.key=1", "no: unknown key"},
      {"margins --controller mrac", "--controller"},
      {"margins --controller l1", "--controller"},
      {"margins --controller desired --omega-min 0", "--omega-min"},
      {"margins --controller desired --omega-max 1e-5", "--omega-max"},
      {"margins --controller desired --points-per-decade 2", "--points-per-decade"},
      {"margins --controller baseline --set plant.V=0", "plant.V"},
      {"l1cond --rel-tol 2", "--rel-tol"},
      {"l1cond --max-rotation 0", "--max-rotation"},
      {"l1cond --set projection.lambda_min=-1", "projection.lambda_min"},
  };
  int i = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const fs::path out = Scratch() / ("bad" + std::to_string(i++));
    const RunResult r = RunAdaptune(c.args + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(c.field), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "wrote under --out";
  }
}

TEST(EvaluatorsCli, MissingOutIsABadInput) {
  const RunResult r = RunAdaptune("cost --controller baseline");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
}

nlohmann::json ReadJson(const fs::path& p) { return nlohmann::json::parse(ReadText(p)); }

TEST(EvaluatorsCli, TdmCheckWritesTheMarginAndEveryVerdict) {
  const fs::path out = Scratch() / "tdm_check";
  const RunResult r = RunAdaptune("tdm --controller baseline --check --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "tdm.json");
  EXPECT_EQ(j.at("time_delay_margin_s"), ">= 0.3");
  EXPECT_EQ(j.at("mode"), "check");
  EXPECT_TRUE(j.at("satisfied").get<bool>());
  EXPECT_EQ(j.at("tried").size(), 31u);  // 0, 0.01, ..., 0.3 (case version 2)
  EXPECT_EQ(j.at("simulations").get<int>(), 31);
  EXPECT_TRUE(j.at("timing").at("wall_time_s").is_number());
  EXPECT_TRUE(j.at("provenance").at("config").is_object());
  EXPECT_NE(r.out.find("stable"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out / "tdm.json.tmp"));
}

TEST(EvaluatorsCli, TdmSearchReportsANumber) {
  const fs::path out = Scratch() / "tdm_search";
  const RunResult r = RunAdaptune("tdm --controller mrac --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "tdm.json");
  ASSERT_TRUE(j.at("time_delay_margin_s").is_number());
  const double m = j.at("time_delay_margin_s").get<double>();
  EXPECT_GT(m, 0.2);  // 0.264 s at the default gains under case version 2
  EXPECT_LT(m, 1.0);
  EXPECT_EQ(j.at("mode"), "search");
  EXPECT_EQ(j.at("tried").size(), j.at("simulations").get<size_t>());
  for (const auto& v : j.at("tried")) {
    EXPECT_TRUE(v.contains("tau_s") && v.contains("stable"));
    if (v.at("tau_s").get<double>() <= m) {
      EXPECT_TRUE(v.at("stable").get<bool>());
    }
  }
}

// tdm --strip: every delay of the grid in strip.csv (columns as documented), the figures, the
// strip's summary and the HQ delay margins in tdm.json.
TEST(EvaluatorsCli, TdmStripAndHqDelayMargin) {
  const fs::path out = Scratch() / "tdm_strip";
  const RunResult r =
      RunAdaptune("tdm --controller mrac --strip 0.2:0.32:13 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "tdm.json");
  const std::string csv = ReadText(out / "strip.csv");
  std::istringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "tau_s,stable,diverged,peak_first_g,peak_last_g");
  std::vector<std::pair<double, bool>> rows;
  while (std::getline(lines, line))
    rows.push_back({std::stod(line), line[line.find(',') + 1] == '1'});
  ASSERT_EQ(rows.size(), 13u);
  EXPECT_EQ(rows.front().first, 0.2);
  EXPECT_EQ(rows[5].first, 0.25);
  EXPECT_EQ(rows.back().first, 0.32);
  // The default MRAC's margin is 0.264 s: stable to 0.26, unstable from 0.27 on.
  const double m = j.at("time_delay_margin_s").get<double>();
  int unstable = 0;
  for (const auto& [tau, stable] : rows) {
    EXPECT_EQ(stable, tau <= m) << tau;
    unstable += !stable;
  }
  const auto& st = j.at("strip");
  EXPECT_EQ(st.at("unstable").get<int>(), unstable);
  EXPECT_EQ(st.at("points").get<int>(), 13);
  EXPECT_EQ(st.at("first_unstable_s").get<double>(), 0.27);
  EXPECT_EQ(st.at("unstable_intervals_s"), nlohmann::json::parse("[[0.27, 0.32]]"));
  for (const char* f : {"strip.png", "strip.svg"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
    EXPECT_FALSE(fs::exists(out / (std::string(f) + ".tmp"))) << f;
  }
  const auto& hq = j.at("hq_delay_margin_s");
  for (const char* L : {"level_1", "level_2", "level_3"}) {
    ASSERT_TRUE(hq.at(L).is_number()) << L;
    EXPECT_LT(hq.at(L).get<double>(), m) << L;
  }
  EXPECT_TRUE(j.at("settings").at("last_window_s") == nlohmann::json::parse("[50, 60]"));
  // --no-plot: the data without the figures.
  const fs::path np = Scratch() / "tdm_strip_noplot";
  ASSERT_EQ(RunAdaptune("tdm --controller baseline --strip 0:0.1:3 --no-plot --out " + np.string())
                .exit_code,
            0);
  EXPECT_TRUE(fs::exists(np / "strip.csv"));
  EXPECT_FALSE(fs::exists(np / "strip.png"));
}

TEST(EvaluatorsCli, CostWritesJAndItsTerms) {
  const fs::path out = Scratch() / "cost";
  const RunResult r = RunAdaptune("cost --controller baseline --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "cost.json");
  const double J = j.at("J").get<double>();
  const auto& t = j.at("terms");
  EXPECT_NEAR(
      J, t.at("linf").get<double>() + t.at("rms").get<double>() + t.at("control").get<double>(),
      1e-12);
  EXPECT_NEAR(J, 0.447 + 0.178 + 0.194, 0.015);
  EXPECT_EQ(j.at("provenance").at("config").at("plant").at("Me"), -77.38);
}

TEST(EvaluatorsCli, MarginsWritesTheKeysOtherToolsReadAndAPlot) {
  const fs::path out = Scratch() / "margins";
  const RunResult r = RunAdaptune("margins --controller desired --plot --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "margins.json");
  EXPECT_NEAR(j.at("time_delay_margin_s").get<double>(), 1.185, 0.003);
  EXPECT_NEAR(j.at("phase_margin_deg").get<double>(), 53.35, 0.3);
  EXPECT_NEAR(j.at("crossover_rad_s").get<double>(), 0.786, 0.0005);
  EXPECT_NEAR(j.at("gain_margin_db").get<double>(), 21.1, 0.05);
  EXPECT_EQ(j.at("gain_crossovers").size(), 1u);
  EXPECT_TRUE(fs::exists(out / "bode.png"));
  EXPECT_GT(fs::file_size(out / "bode.png"), 10000u);
  EXPECT_FALSE(fs::exists(out / "bode.png.tmp"));
}

TEST(EvaluatorsCli, L1CondWritesEveryCase) {
  const fs::path out = Scratch() / "l1cond";
  const RunResult r = RunAdaptune("l1cond --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = ReadJson(out / "l1cond.json");
  EXPECT_DOUBLE_EQ(j.at("alpha").get<double>(), 18.5);
  ASSERT_EQ(j.at("cases").size(), 4u);
  for (const auto& c : j.at("cases")) {
    EXPECT_FALSE(c.at("known_lambda").at("satisfied").get<bool>());
    EXPECT_TRUE(c.at("G_l1").at("converged").get<bool>());
  }
  EXPECT_NE(r.out.find("||H||_L1"), std::string::npos) << r.out;
}

}  // namespace
