// adaptune bench --batch and --kernel: the batched kernel's timing line, the single-run kernel's
// instruction set, and their bad inputs (exit 2, the field named).
#include <gtest/gtest.h>

#include <string>

#include "adaptune/src/json_reader.h"
#include "adaptune/src/simulator.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

using testing::RunCli;

Json LastLine(const std::string& output) {
  const size_t end = output.find_last_not_of('\n');
  const size_t begin = output.rfind('\n', end);
  return Json::parse(output.substr(begin == std::string::npos ? 0 : begin + 1));
}

TEST(Bench, BatchReportsPerRunEquivalentAndTheSameRuns) {
  const std::string config = " --config " + testing::PaperConfigPath();
  const testing::CliResult one = RunCli("bench --controller l1 --runs 8 --batch 1" + config);
  const testing::CliResult four = RunCli("bench --controller l1 --runs 8 --batch 4" + config);
  ASSERT_EQ(one.exit_code, 0) << one.output;
  ASSERT_EQ(four.exit_code, 0) << four.output;
  const Json a = LastLine(one.output), b = LastLine(four.output);
  EXPECT_EQ(a["batch"], 1);
  EXPECT_EQ(a["lanes"], 1);
  EXPECT_EQ(b["batch"], 4);
  EXPECT_GE(b["lanes"].get<int>(), 2);
  EXPECT_EQ(b["runs"], 8);
  EXPECT_EQ(b["simulations_per_run"], 1.0);
  EXPECT_GT(b["seconds_per_run"].get<double>(), 0.0);
  // Every run is the same loop's: 1 + 8 runs (warm-up included) against 4 + 8, one final nz
  // each, the same bits in both kernels.
  EXPECT_DOUBLE_EQ(a["checksum"].get<double>() / 9.0, b["checksum"].get<double>() / 12.0);
}

TEST(Bench, BadBatchIsRefusedNamingTheField) {
  const std::string config = " --config " + testing::PaperConfigPath();
  for (const std::string& args :
       {std::string("--batch 3"), std::string("--batch 0"), std::string("--batch 16")}) {
    const testing::CliResult r = RunCli("bench --runs 8 " + args + config);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find("--batch"), std::string::npos) << r.output;
  }
  const testing::CliResult runs = RunCli("bench --runs 6 --batch 4" + config);
  EXPECT_EQ(runs.exit_code, 2) << runs.output;
  EXPECT_NE(runs.output.find("--runs"), std::string::npos) << runs.output;
  const testing::CliResult what = RunCli("bench --what cost --runs 4 --batch 4" + config);
  EXPECT_EQ(what.exit_code, 2) << what.output;
  EXPECT_NE(what.output.find("--batch"), std::string::npos) << what.output;
}

TEST(Bench, KernelChoosesTheSingleRunKernelsInstructionSetWithTheSameBits) {
  const std::string config = " --config " + testing::PaperConfigPath();
  const bool avx512 = BestKernelIsa() == LanesIsa::kAvx512;
  const testing::CliResult best = RunCli("bench --controller mrac --runs 4" + config);
  const testing::CliResult generic =
      RunCli("bench --controller mrac --runs 4 --kernel generic" + config);
  ASSERT_EQ(best.exit_code, 0) << best.output;
  ASSERT_EQ(generic.exit_code, 0) << generic.output;
  const Json b = LastLine(best.output), g = LastLine(generic.output);
  EXPECT_EQ(b["kernel"], avx512 ? "avx512" : "generic");
  EXPECT_EQ(g["kernel"], "generic");
  EXPECT_EQ(b["checksum"].get<double>(), g["checksum"].get<double>());
  const testing::CliResult wide =
      RunCli("bench --controller mrac --runs 4 --kernel avx512" + config);
  if (avx512) {
    ASSERT_EQ(wide.exit_code, 0) << wide.output;
    EXPECT_EQ(LastLine(wide.output)["kernel"], "avx512");
    EXPECT_EQ(LastLine(wide.output)["checksum"].get<double>(), g["checksum"].get<double>());
  } else {
    EXPECT_EQ(wide.exit_code, 2) << wide.output;
    EXPECT_NE(wide.output.find("--kernel"), std::string::npos) << wide.output;
  }
  for (const std::string& args :
       {std::string("--kernel avx2"), std::string("--kernel x"),
        std::string("--kernel generic --batch 4"), std::string("--kernel generic --what cost")}) {
    const testing::CliResult r = RunCli("bench --runs 4 " + args + config);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_NE(r.output.find("--kernel"), std::string::npos) << args << ": " << r.output;
  }
}

}  // namespace
}  // namespace adaptune
