// The paper-case multi-objective problem and the `pareto` subcommand: objectives against the
// evaluators called directly and against the subcommands a row's command runs, the margin cap,
// byte-identical fronts for 1 and 2 threads, resume after generation k, bad input.
#include "adaptune/tuner/pareto.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <set>

#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/src/simulate_in_tasks.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/tune.h"
#include "adaptune/version.h"
#include "tests/test_util.h"

namespace adaptune::tuner {
namespace {

namespace fs = std::filesystem;
using testing::PaperCase;
using testing::ReadText;
using testing::RunArgv;
using testing::TempDir;

ParetoProblem MakeProblem(const CaseConfig& cfg, ControllerKind k,
                          MarginScan scan = MarginScan::kScreen) {
  return ParetoProblem(cfg, k, ReadTunerOptions(cfg.tuner).genes(k), ReadParetoOptions(cfg), scan);
}

TEST(ParetoProblem, ObjectivesAreTheEvaluatorsOnTheGenesGains) {
  // The config's own MRAC gains: J from TuningCost and the margin from the full search with
  // tdm.max_delay at the cap, computed here on the case with the gains as they are: the
  // search's problem scans in pareto.screen_scan_step, the verification's in tdm.scan_step.
  const CaseConfig cfg = PaperCase({"pareto.max_margin_s=0.5"});
  const CostTerms cost = TuningCost(cfg, ControllerKind::kMrac);
  for (auto [scan, step] : {std::pair{MarginScan::kScreen, 0.05}, {MarginScan::kFull, 0.01}}) {
    const ParetoProblem p = MakeProblem(cfg, ControllerKind::kMrac, scan);
    EXPECT_EQ(p.scan_step(), step);
    const auto v = p.Evaluate(p.tuning().ConfigGenes());
    CaseConfig c = cfg;
    c.tdm.max_delay = 0.5;
    c.tdm.scan_step = step;
    const TdmResult m = TimeDelayMargin(c, ControllerKind::kMrac);
    ASSERT_EQ(v.objectives.size(), 2u);
    EXPECT_EQ(v.objectives[0], cost.J);
    EXPECT_EQ(v.objectives[1], -m.margin_s) << step;
    EXPECT_FALSE(m.at_least);  // the config's gains: 0.264 s, below the cap
    EXPECT_NEAR(m.margin_s, 0.264, 0.002);
    EXPECT_EQ(v.extras[ParetoProblem::kMarginAtCap], 0.0);
    EXPECT_EQ(v.extras[ParetoProblem::kMarginRuns], m.simulations());
    EXPECT_EQ(p.Natural(v.objectives, 1), m.margin_s);
  }
}

TEST(ParetoProblem, MarginIsCappedAndTheHqObjectiveIsLevel2) {
  // A cap below the margin: every scanned delay up to it is stable, the objective is the cap.
  const CaseConfig cfg = PaperCase({"pareto.max_margin_s=0.1", "pareto.read_margins_s=[0.1]",
                                    "pareto.objectives=[\"J\",\"time_delay_margin\","
                                    "\"hq_delay_margin\"]"});
  const ParetoProblem p = MakeProblem(cfg, ControllerKind::kMrac);
  const auto v = p.Evaluate(p.tuning().ConfigGenes());
  ASSERT_EQ(v.objectives.size(), 3u);
  EXPECT_EQ(v.objectives[1], -0.1);
  EXPECT_EQ(v.extras[ParetoProblem::kMarginAtCap], 1.0);
  CaseConfig c = cfg;
  c.tdm.max_delay = 0.1;
  const HqDelayMargin hq = HqDelayMargins(c, ControllerKind::kMrac);
  ASSERT_TRUE(hq.margin_s[1].has_value());
  EXPECT_EQ(v.objectives[2], -*hq.margin_s[1]);
  EXPECT_NEAR(*hq.margin_s[1], 0.08, 1e-9);  // what `adaptune tdm` reports for these gains
}

// A generation evaluated as one batch (cost runs and full margin searches as lanes across the
// points, TimeDelayMargins) gives every point exactly what Evaluate gives, with the HQ margin
// objective too, and through the NSGA-II evaluator with 1 and 2 threads.
TEST(ParetoProblem, EvaluateBatchIsEvaluateBitForBit) {
  const std::uint64_t fallbacks = BatchFallbacks();
  const CaseConfig cfg = PaperCase({"pareto.max_margin_s=0.5", "pareto.read_margins_s=[0.3]",
                                    "pareto.objectives=[\"J\",\"time_delay_margin\","
                                    "\"hq_delay_margin\"]"});
  const ParetoProblem p = MakeProblem(cfg, ControllerKind::kMrac);
  ASSERT_TRUE(p.HasEvaluateBatch());
  std::vector<Genes> points = {p.tuning().ConfigGenes()};
  for (double g : {-5.0, -5.5, -7.0}) {
    Genes x = p.tuning().ConfigGenes();
    for (int i = 0; i < 3; ++i) x[i] = g;
    points.push_back(x);
  }
  std::vector<ParetoProblem::Value> one;
  std::set<double> margins;
  for (const Genes& x : points) {
    one.push_back(p.Evaluate(x));
    margins.insert(one.back().objectives[1]);
  }
  EXPECT_GE(margins.size(), 3u);  // points with different margins, some below the cap
  const std::vector<ParetoProblem::Value> all = p.EvaluateBatch(points);
  ASSERT_EQ(all.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(all[i].objectives, one[i].objectives) << i;
    EXPECT_EQ(all[i].extras, one[i].extras) << i;
  }
  for (int threads : {1, 2}) {
    const std::vector<MoIndividual> ev = EvaluateAll(p, BatchEvaluator(threads), points);
    ASSERT_EQ(ev.size(), points.size());
    for (size_t i = 0; i < points.size(); ++i) EXPECT_EQ(ev[i].f, one[i].objectives) << i;
  }
  EXPECT_EQ(BatchFallbacks(), fallbacks);
}

TEST(ParetoOptions, BadFieldsAreNamed) {
  auto field = [](const std::vector<std::string>& sets) {
    try {
      ReadParetoOptions(PaperCase(sets));
    } catch (const ConfigError& e) {
      return e.path();
    }
    return std::string("(none)");
  };
  EXPECT_EQ(field({}), "(none)");
  EXPECT_EQ(field({"pareto.objectives=[\"J\",\"stability\"]"}), "pareto.objectives[1]");
  EXPECT_EQ(field({"pareto.objectives=[\"J\",\"J\"]"}), "pareto.objectives[1]");
  EXPECT_EQ(field({"pareto.objectives=[\"J\"]"}), "pareto.objectives");
  EXPECT_EQ(field({"pareto.population=3"}), "pareto.population");
  EXPECT_EQ(field({"pareto.population=4.5"}), "pareto.population");
  EXPECT_EQ(field({"pareto.reference_point.J=0"}), "pareto.reference_point.J");
  EXPECT_EQ(field({"pareto.reference_point.time_delay_margin_s=1.0"}),
            "pareto.reference_point.time_delay_margin_s");
  EXPECT_EQ(field({"pareto.max_margin_s=3"}), "pareto.max_margin_s");
  EXPECT_EQ(field({"pareto.max_margin_s=0.555"}), "pareto.max_margin_s");  // not k * 0.01
  EXPECT_EQ(field({"pareto.max_margin_s=0.55"}), "(none)");
  EXPECT_EQ(field({"pareto.screen_scan_step=0.005"}), "pareto.screen_scan_step");  // < 0.01
  EXPECT_EQ(field({"pareto.screen_scan_step=0.015"}), "pareto.screen_scan_step");  // not m 0.01
  EXPECT_EQ(field({"pareto.screen_scan_step=2"}), "pareto.screen_scan_step");      // > the cap
  EXPECT_EQ(field({"pareto.screen_scan_step=0.03"}), "pareto.max_margin_s");       // 1 != k 0.03
  EXPECT_EQ(field({"pareto.screen_scan_step=0.01"}), "(none)");
  EXPECT_EQ(field({"pareto.read_margins_s=[0.2,1.5]"}), "pareto.read_margins_s[1]");
  EXPECT_EQ(field({"pareto.mutation_probability=2"}), "pareto.mutation_probability");
  EXPECT_EQ(field({"pareto.extra=1"}), "pareto.extra");
}

TEST(ParetoFront, BestJAtMargin) {
  const std::vector<double> J = {0.1, 0.2, 0.4}, m = {0.15, 0.3, 0.5};
  EXPECT_EQ(BestJAtMargin(J, m, 0.3), 1u);
  EXPECT_EQ(BestJAtMargin(J, m, 0.1), 0u);
  EXPECT_EQ(BestJAtMargin(J, m, 0.45), 2u);
  EXPECT_FALSE(BestJAtMargin(J, m, 0.6).has_value());
}

// The CLI on a small run: 4 individuals, 2 generations, margins capped at 0.5 s.
class ParetoCli : public ::testing::Test {
 protected:
  std::vector<std::string> Args(const std::string& out, int threads, int generations,
                                const std::string& population = "4") {
    return {"pareto",
            "--config",
            testing::PaperConfigPath(),
            "--controller",
            "mrac",
            "--population",
            population,
            "--max-generations",
            std::to_string(generations),
            "--max-margin",
            "0.5",
            "--threads",
            std::to_string(threads),
            "--quiet",
            "--no-plot",
            "--out",
            out};
  }
  TempDir dir_{"pareto-cli"};
};

TEST_F(ParetoCli, OneAndTwoThreadsGiveByteIdenticalFrontsAndResumeEqualsUninterrupted) {
  const std::string one = dir_ / "one", two = dir_ / "two", part = dir_ / "part";
  auto r = RunArgv(Args(one, 1, 2));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunArgv(Args(two, 2, 2));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string front = ReadText(one + "/front.csv");
  EXPECT_EQ(front, ReadText(two + "/front.csv"));
  EXPECT_EQ(ReadText(one + "/history.csv"), ReadText(two + "/history.csv"));
  // Stopped after generation 1, then resumed to 2 with another thread count.
  r = RunArgv(Args(part, 2, 1));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(ReadText(part + "/history.csv"), ReadText(one + "/history.csv"));
  // A bad --max-generations on resume is named once, with the field, and changes nothing.
  const std::string checkpoint = ReadText(part + "/checkpoint.json");
  r = RunArgv({"pareto", "--resume", part, "--max-generations", "5.5", "--quiet", "--no-plot"});
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("adaptune: error: --max-generations 5.5: pareto.max_generations: "
                          "expected an integer in [0, 1e9], got 5.5\n"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(ReadText(part + "/checkpoint.json"), checkpoint);
  r = RunArgv({"pareto", "--resume", part, "--max-generations", "2", "--threads", "1", "--quiet",
               "--no-plot"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadText(part + "/front.csv"), front);
  EXPECT_EQ(ReadText(part + "/history.csv"), ReadText(one + "/history.csv"));
  Json a = Json::parse(ReadText(one + "/checkpoint.json")),
       b = Json::parse(ReadText(part + "/checkpoint.json"));
  EXPECT_EQ(a["states"].dump(), b["states"].dump());

  // front.json: counts, hypervolume recomputed from front.csv against the stated reference.
  const Json j = Json::parse(ReadText(one + "/front.json"));
  ASSERT_EQ(j["fronts"].size(), 1u);
  const Json& f = j["fronts"][0];
  EXPECT_EQ(f["evaluations"], 12);
  EXPECT_EQ(j["reference_point"]["J"], 1.0);
  EXPECT_EQ(j["reference_point"]["time_delay_margin_s"], 0.0);
  std::istringstream in(front);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("controller,G_nz,G_q,G_eI,gamma_lambda,J,time_delay_margin_s,", 0), 0u)
      << line;
  std::vector<std::vector<double>> pts;
  std::vector<std::string> commands;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    ASSERT_GE(cells.size(), 13u);
    pts.push_back({std::stod(cells[5]), -std::stod(cells[6])});
    EXPECT_LE(std::stod(cells[6]), 0.5);
    EXPECT_LE(std::stod(cells[11]), 0.5);  // the screen's margin of the point
    commands.push_back(cells[12]);
  }
  // The front is the verified final population's: all 4 points searched again on the full scan.
  EXPECT_EQ(j["format"], "adaptune-pareto-front-3");
  EXPECT_EQ(f["verification"]["verified"], true);
  EXPECT_EQ(f["verification"]["points_verified"], 4);
  EXPECT_EQ(f["verification"]["scan_step_s"], 0.01);
  EXPECT_EQ(f["verification"]["screen_scan_step_s"], 0.05);
  EXPECT_EQ(f["points"], pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t k = 0; k < pts.size(); ++k) EXPECT_FALSE(Dominates(pts[k], pts[i]));
  EXPECT_NEAR(f["hypervolume"].get<double>(), Hypervolume(pts, {1.0, 0.0}), 1e-12);
  EXPECT_GT(f["hypervolume"].get<double>(), 0.0);

  // The first row's command, run in the output directory, gives its J and margin exactly.
  const std::string bin = fs::path(ADAPTUNE_BINARY).parent_path().string();
  const std::string sh =
      "cd '" + one + "' && PATH='" + bin + "':$PATH && " + commands[0] + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(sh.c_str()), 0) << sh;
  const Json cost = Json::parse(ReadText(one + "/point-mrac-0/cost.json"));
  const Json tdm = Json::parse(ReadText(one + "/point-mrac-0/tdm.json"));
  EXPECT_EQ(cost["J"].get<double>(), pts[0][0]);
  const Json& m = tdm["time_delay_margin_s"];
  EXPECT_EQ(m.is_number() ? m.get<double>() : 0.5, -pts[0][1]) << tdm.dump();
}

TEST_F(ParetoCli, BadInputExitsTwoNamingTheFieldAndWritesNothing) {
  struct Case {
    std::vector<std::string> extra;
    std::string field;
  };
  const std::vector<Case> cases = {
      {{"--set", "pareto.objectives=[\"J\",\"time_delay_margin\",\"overshoot\"]"},
       "pareto.objectives[2]"},
      {{"--set", "pareto.reference_point.J=-1"}, "pareto.reference_point.J"},
      {{"--set", "pareto.reference_point.time_delay_margin_s=0.5"},
       "pareto.reference_point.time_delay_margin_s"},
      {{}, "pareto.population"},
      {{"--controllers", "mrac,baseline"}, "--controllers"},
      {{"--tuned", "mrac=/nonexistent/result.json"}, "--tuned"},
  };
  for (const auto& c : cases) {
    const std::string out = dir_ / "bad";
    std::vector<std::string> args = Args(out, 1, 1, c.extra.empty() ? "3" : "4");
    if (!c.extra.empty() && c.extra[0] == "--controllers")
      args.erase(args.begin() + 3, args.begin() + 5);
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    const auto r = RunArgv(args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.field), std::string::npos) << c.field << ": " << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.field;
  }
  // A damaged checkpoint is refused.
  const std::string part = dir_ / "part";
  ASSERT_EQ(RunArgv(Args(part, 1, 0)).exit_code, 0);
  std::string cp = ReadText(part + "/checkpoint.json");
  const size_t at = cp.find("\"generation\": 0");
  ASSERT_NE(at, std::string::npos);
  cp.replace(at, 15, "\"generation\": 1");
  std::ofstream(part + "/checkpoint.json") << cp;
  const auto r = RunArgv({"pareto", "--resume", part, "--max-generations", "2", "--quiet"});
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("checkpoint.checksum"), std::string::npos) << r.output;
  const auto r2 = RunArgv({"pareto", "--resume", part, "--population", "8", "--quiet"});
  EXPECT_EQ(r2.exit_code, 2) << r2.output;
  EXPECT_NE(r2.output.find("--population cannot be combined with --resume"), std::string::npos);
}

// A checkpoint says which program wrote it: another version's, or one of the format before
// that (which does not say), is refused; this version's from another commit resumes with a
// warning, and front.json records the writer.
TEST_F(ParetoCli, ACheckpointNamesItsWriter) {
  const std::string part = dir_ / "writer";
  ASSERT_EQ(RunArgv(Args(part, 1, 0)).exit_code, 0);
  const std::string file = part + "/checkpoint.json";
  const Json cp = Json::parse(ReadText(file));
  EXPECT_EQ(cp["format"], kParetoCheckpointFormat);
  EXPECT_EQ(cp["version"], kVersion);
  EXPECT_EQ(cp["git_commit"], kGitCommit);
  const std::vector<std::string> resume = {"pareto", "--resume", part,       "--max-generations",
                                           "1",      "--quiet",  "--no-plot"};
  auto refused = [&](const std::function<void(Json&)>& edit, const std::string& expect) {
    Json c = cp;
    c.erase("checksum");
    edit(c);
    std::ofstream(file) << SealCheckpoint(c).dump(1);
    const auto r = RunArgv(resume);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(file + ": checkpoint." + expect), std::string::npos) << r.output;
  };
  refused([](Json& c) { c["version"] = "0.0.9"; }, "version: written by adaptune 0.0.9 (commit " +
                                                       std::string(kGitCommit) + "), this is " +
                                                       kVersion + ": not resumed");
  refused([](Json& c) { c.erase("git_commit"); }, "git_commit missing");
  refused(
      [](Json& c) {
        c["format"] = "adaptune-pareto-checkpoint-1";
        c.erase("version");
        c.erase("git_commit");
      },
      "format adaptune-pareto-checkpoint-1 was written by an older adaptune and does not say "
      "which version it was");

  Json c = cp;
  c.erase("checksum");
  c["git_commit"] = "0123456789ab";
  std::ofstream(file) << SealCheckpoint(c).dump(1);
  const auto r = RunArgv(resume);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("adaptune pareto: warning: the checkpoint was written by adaptune " +
                          std::string(kVersion) + " of commit 0123456789ab, this is commit " +
                          kGitCommit),
            std::string::npos)
      << r.output;
  const Json front = Json::parse(ReadText(part + "/front.json"));
  EXPECT_EQ(front["timing"]["resumed_from"],
            (Json{{"version", kVersion}, {"git_commit", "0123456789ab"}}));
  EXPECT_EQ(Json::parse(ReadText(file))["git_commit"], kGitCommit);
}

}  // namespace
}  // namespace adaptune::tuner
