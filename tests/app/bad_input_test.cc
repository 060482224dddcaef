// Nonsense input, every case of the hardening campaign: exit 2, one message naming
// the key or flag and the rule, nothing written under --out, no crash, hang or runaway memory.
// And the edge cases that are results, not errors (a diverging desired loop, an L1 norm that
// stops at its step cap).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "adaptune/src/json_reader.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::PaperConfigPath;
using testing::RunCli;
using testing::TempDir;

struct Bad {
  std::string args;    // after the subcommand's --config; shell-quoted where needed
  std::string expect;  // a part of the message: the key or flag and the rule
};

size_t Lines(const std::string& s) { return std::count(s.begin(), s.end(), '\n'); }

void ExpectRefused(const TempDir& tmp, const std::vector<Bad>& cases) {
  int i = 0;
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args);
    const std::string out = tmp / ("out" + std::to_string(i++));
    const std::string sub = c.args.substr(0, c.args.find(' '));
    const std::string rest = c.args.substr(c.args.find(' '));
    const bool own_config = rest.find("--config ") != std::string::npos;
    const auto r =
        RunCli(sub + (own_config ? "" : " --config " + PaperConfigPath()) + rest + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << "expected: " << c.expect << "\n"
                                                          << r.output;
    EXPECT_EQ(Lines(r.output), 1u) << r.output;
    EXPECT_EQ(r.output.rfind("adaptune: error: ", 0), 0u) << r.output;
    EXPECT_FALSE(fs::exists(out)) << "wrote under --out";
  }
}

TEST(BadInput, ResourceCapsRefuseBeforeAnyWork) {
  TempDir tmp("bad-caps");
  ExpectRefused(
      tmp,
      {// A scan of 1e11 delays once crashed (int overflow, an empty step list).
       {"tdm --controller desired --set tdm.max_delay=1e9", "tdm.max_delay / tdm.scan_step <= 1e6"},
       {"tdm --controller baseline --set tdm.scan_step=1e-6 --set tdm.resolution=1e-7",
        "tdm.max_delay / tdm.scan_step <= 1e6"},
       {"map --axis plant.Ma=-1:0:99999999", "--axis plant.Ma: points = 99999999 violates points"},
       {"map --axis plant.Ma=-1:0:999999 --axis plant.Mq=-1:0:5",
        "--axis: 4999995 cells violates cells <= map.max_cells = 100000 (raise it with --set "
        "map.max_cells=N)"},
       {"simulate --set sim.dt=1e-7",
        "above the cap sim.max_steps = 10000000 (raise it with --set "
        "sim.max_steps=N"},
       {"simulate --horizon 1e7", "--horizon = 10000000 s is 10000000000 steps"},
       {"simulate --set sim.horizon=1e9", "sim.horizon = 1000000000 s is 1000000000000 steps"},
       {"simulate --set sim.dt=1e-300", "sim.horizon = 25 s is"},
       {"tdm --controller mrac --set tdm.horizon=20000", "tdm.horizon = 20000 s is 20000000 steps"},
       {"map --set map.after_step=1e5", "map.after_step = 100001 s is"},
       {"simulate --set sim.max_steps=3000000000",
        "sim.max_steps = 3000000000 violates |sim.max_steps| <= 2147483647"},
       {"simulate --config /dev/zero", "/dev/zero is larger than 64 MiB"},
       {"simulate --command /dev/zero", "--command: /dev/zero is larger than 64 MiB"},
       {"l1cond --max-rotation 1e-12",
        "--max-rotation: 1e-12 is not a finite number in [1e-09, 1]"},
       {"l1cond --max-steps 0", "--max-steps: 0 is not an integer in [1, 1000000000]"},
       {"margins --controller baseline --points-per-decade 300000000",
        "--points-per-decade: 300000000 is not an integer in [10, 100000]"},
       {"map --threads 99999", "--threads: 99999 is not an integer in [0, 4096]"}});
}

TEST(BadInput, SetPathsAreParsedStrictly) {
  TempDir tmp("bad-set");
  ExpectRefused(
      tmp,
      {{"simulate --set plant..Ma=5", "\"plant..Ma\" is not a path of the form key(.key|[index])*"},
       {"simulate --set plant.Ma.=5", "\"plant.Ma.\" is not a path"},
       {"simulate --set .plant.Ma=5", "\".plant.Ma\" is not a path"},
       {"simulate --set 'mrac.gamma[1x]=5'", "\"mrac.gamma[1x]\" is not a path"},
       {"simulate --set 'mrac.gamma[ 1]=5'", "\"mrac.gamma[ 1]\" is not a path"},
       {"simulate --set 'mrac.gamma[]=5'", "\"mrac.gamma[]\" is not a path"},
       {"simulate --set 'mrac.gamma[9]=5'", "mrac.gamma[9]: no such array element"},
       {"simulate --set =5", "is not of the form PATH=JSON"},
       {"simulate --set 'mrac.gamma=[1e400,1,1]'", "--set mrac.gamma at [0]: number overflow"},
       {"simulate --set 'plant={\"Ma\":1,\"Ma\":2}'", "--set plant: duplicate key Ma"},
       {"simulate --set 'mrac.gamma=[1,2'", "--set mrac.gamma: malformed JSON"},
       {"simulate --set '$comment=\xff\xfe'", "--set $comment: the value is not valid UTF-8"},
       {"simulate --set no.such.key=1", "no: unknown key"},
       {"simulate --set plant.Mx=1", "plant.Mx: unknown key"}});
}

TEST(BadInput, ConfigFilesAreReadStrictly) {
  TempDir tmp("bad-config");
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = tmp / name;
    std::ofstream(p) << text;
    return p;
  };
  std::string paper = testing::ReadText(PaperConfigPath());
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string t = paper;
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    return t;
  };
  const std::vector<std::pair<std::string, std::string>> cases{
      // 1e400 once ended in exit 1 with json.exception.out_of_range.406 and no key named.
      {with("\"dt\": 0.001", "\"dt\": 1e400"), "at sim.dt: number overflow parsing '1e400'"},
      // A duplicate key once silently took the last value.
      {with("\"dt\": 0.001", "\"dt\": 0.001, \"dt\": 0.002"), "duplicate key sim.dt"},
      {with("\"sim\": {", "\"sim\": {\"horizon\": 5, "), "duplicate key sim.horizon"},
      {with("\"dt\": 0.001", "\"dt\": 0.001,"), "malformed JSON"},
      {"", "malformed JSON"},
      {with("\"$comment\": \"", "\"$comment\": \"\xff"), "malformed JSON"},
  };
  int i = 0;
  for (const auto& [text, expect] : cases) {
    SCOPED_TRACE(expect);
    const std::string cfg = write("c" + std::to_string(i) + ".json", text);
    const std::string out = tmp / ("o" + std::to_string(i++));
    const auto r = RunCli("simulate --config " + cfg + " --out " + out);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(expect), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(cfg), std::string::npos) << "the file is named: " << r.output;
    EXPECT_EQ(Lines(r.output), 1u) << r.output;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(BadInput, NonsenseValuesAreRefusedByName) {
  TempDir tmp("bad-values");
  ExpectRefused(
      tmp,
      {{"simulate --horizon inf", "--horizon: inf is not a finite number"},
       {"simulate --horizon -5", "--horizon: -5 is not a finite number"},
       {"simulate --horizon nan", "--horizon: nan is not a finite number"},
       {"simulate --every 0", "--every: 0 is not an integer"},
       {"simulate --set 'input.actuator.num=[0]'", "input.actuator.num: all coefficients are zero"},
       {"simulate --set 'input.structural_filter.num=[0,0]'",
        "input.structural_filter.num: all coefficients are zero"},
       {"simulate --set plant.alpha_break_deg=0", "plant.alpha_break_deg = 0 violates 0 <"},
       {"simulate --set plant.alpha_break_deg=-3", "plant.alpha_break_deg = -3 violates"},
       {"tdm --controller baseline --check --required nan", "--required: nan is not a finite"},
       {"tune --controller mrac --seed 9007199254740993",
        "tuner.seed: expected an integer in [0, 2^53], got 9007199254740993"},
       {"tune --controller mrac --population 3000000000",
        "--population 3000000000: tuner.population = 3000000000 violates"},
       // A flag that sets a config field is named with it; a --set of the field is not a flag.
       {"tune --crossover foo", "--crossover foo: tuner.crossover = \"foo\" violates"},
       {"tune --tournament-size 100",
        "--tournament-size 100: tuner.tournament_size = 100 violates"},
       {"tune --set tuner.population=2", "error: tuner.population = 2 violates"},
       // The value's own check (ApplyOverride's, which names --set FIELD) names the flag too.
       {"tune --controller mrac --population 1e400",
        "error: --population 1e400: tuner.population: "},
       {"tune --controller mrac --screen-scan-step 5",
        "error: --screen-scan-step 5: tuner.screen_scan_step = 5 violates tdm.resolution"},
       {"tune --controller mrac --verification-grid 0.1",
        "error: --verification-grid 0.1: tuner.verification_grid = 0.1 violates"},
       {"pareto --population 3", "--population 3: pareto.population = 3 violates"},
       {"pareto --seed x", "--seed x: pareto.seed: expected an integer"},
       // Echoed as read: 1e300 was once cast to a long before its range check (undefined
       // behaviour, which the sanitizer job reports; x86 printed -9223372036854775808).
       {"tune --controller mrac --set tuner.population=1e300",
        "tuner.population = " + FormatNumber(1e300) + " violates"},
       {"map --controllers ''", "--controllers: no controller given"},
       {"frf --controllers ''", "--controllers: no controller given"},
       {"map --controllers mrac,", "--controllers"},
       {"tune --controller mrac --set 'baseline.ky=[1e3,1e3,-1e3]'",
        "baseline.ky: the desired loop (the baseline gains on the design plant) diverges"},
       // A command the desired loop cannot follow within sim.divergence_nz is the command's
       // fault, not the baseline gains' (it was once blamed on baseline.ky).
       {"cost --set 'command.steps=[[1,100]]'",
        "command: the desired loop's response to a command of peak 100 g leaves "
        "sim.divergence_nz = 50 g"},
       // A zero padding of 1e9 once overflowed an int and looped forever.
       {"frf --controllers desired --set frf.zero_pad=1000000000",
        "frf.zero_pad = 1000000000 violates 1 <= frf.zero_pad <= 64"},
       // The L1 norms once failed as an internal error (exit 1) for k of 1e20.
       {"l1cond --set l1.k=1e20", "l1.k = 1e+20 violates l1.k <= 1e9 rad/s"},
       {"simulate --command steps:0x1=1", "--command: bad time in \"0x1=1\""},
       {"simulate --command steps:1=1junk", "--command: bad value in \"1=1junk\""},
       {"simulate --command steps:1=1,", "--command: a trailing comma"},
       // strtod reads hex and skips spaces; flags take decimal numbers only.
       {"simulate --horizon 0x10", "--horizon: \"0x10\" is not a decimal number"},
       {"simulate --horizon ' 5'", "--horizon: \" 5\" is not a decimal number"},
       {"simulate --every ' 5'", "--every: \" 5\" is not an integer"},
       // An empty value is not the option left out.
       {"simulate --config ''", "--config: an empty value"},
       {"reproduce --profile ''", "--profile: an empty value"},
       {"map --grid ''", "--grid: an empty value"},
       {"hq --delays 0.1,0.1", "--delays: 0.1 is given twice"},
       // Repeated, the lists are one.
       {"hq --delays 0.1 --delays 0.2,0.1", "--delays: 0.1 is given twice"},
       // CLI11's delimiter once dropped an empty item: 0.1,,0.2 ran as 0.1,0.2.
       {"hq --delays 0.1,,0.2", "--delays item 2 of \"0.1,,0.2\" is empty"},
       {"hq --delays 0.1,", "--delays item 2 of \"0.1,\" is empty"},
       {"hq --delays ,0.1", "--delays item 1 of \",0.1\" is empty"},
       {"hq --delays 0.1,0x10", "--delays item 2 of \"0.1,0x10\": \"0x10\" is not a decimal"},
       {"hq --delays 0.1,-1", "--delays item 2 of \"0.1,-1\": -1 is not a finite number in"},
       {"hq --delays ''", "--delays: an empty value"},
       // Every draw was once inf: max / min overflows before its log is taken.
       {"montecarlo --set 'montecarlo.parameters[1]={\"path\":\"plant.Mq\",\"distribution\":"
        "\"loguniform\",\"min\":1e-300,\"max\":1e9}'",
        "montecarlo.parameters[1].max / montecarlo.parameters[1].min finite"},
       {"simulate --set 'plant.Ma= -0.5'", "--set plant.Ma: the value \" -0.5\" has a space"},
       {"simulate --set 'plant.Ma=-0.5 '", "--set plant.Ma: the value \"-0.5 \" has a space"},
       {"nonesuch --horizon 2", "\"nonesuch\" is not a subcommand"}});
}

// Without a subcommand CLI11 says "A subcommand is required" whatever came instead; an unknown
// option before the subcommand is named.
TEST(BadInput, AnUnknownOptionWithoutASubcommandIsNamed) {
  for (const std::string args : {"--bogus", "--bogus=3", "--horizon 2"}) {
    SCOPED_TRACE(args);
    const auto r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    const std::string flag = args.substr(0, args.find(' '));
    EXPECT_EQ(r.output, "adaptune: error: " + flag +
                            " is not an option of adaptune; a subcommand's options follow it "
                            "(adaptune --help lists the subcommands, adaptune SUBCOMMAND --help "
                            "their options)\n");
  }
  // The options adaptune has still work without a subcommand.
  EXPECT_EQ(RunCli("--version").exit_code, 0);
  EXPECT_EQ(RunCli("--help").exit_code, 0);
  const auto none = RunCli("");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_NE(none.output.find("A subcommand is required"), std::string::npos) << none.output;
}

// Arguments a command does not take are named in the order given, even when a required option
// is missing too (CLI11 checks the required options first: a misspelt flag once read as "--out
// is required", and CLI11's own message lists them last to first).
TEST(BadInput, UnexpectedArgumentsAreNamedInOrderBeforeAMissingRequiredOption) {
  for (const auto& [args, want] : std::vector<std::pair<std::string, std::string>>{
           {"simulate --contrller mrac",
            "the following arguments were not expected: --contrller mrac"},
           {"simulate -x", "the following argument was not expected: -x"},
           {"-x simulate", "the following argument was not expected: -x"},
           {"tune --controller mrac --sed 3", "the following arguments were not expected: --sed 3"},
           {"simulate --out never-written --contrller mrac",
            "the following arguments were not expected: --contrller mrac"}}) {
    SCOPED_TRACE(args);
    const auto r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_EQ(r.output, "adaptune: error: " + want + " (see --help)\n");
  }
  EXPECT_FALSE(fs::exists("never-written"));
  // Without an unexpected argument, the missing option is what is reported.
  const auto r = RunCli("simulate --controller mrac");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(r.output, "adaptune: error: --out is required (see --help)\n");
}

// A command table is read strictly: two decimal fields a line, a header only as the first line.
TEST(BadInput, CommandTablesAreReadStrictly) {
  TempDir tmp("bad-table");
  std::vector<Bad> cases;
  const std::vector<std::pair<std::string, std::string>> tables = {
      {"0,1e400\n1,2\n", "t1.csv:1: r = \"1e400\" is not a finite decimal number"},
      {"0,abc\n1,2\n", "t2.csv:1: r = \"abc\" is not a finite decimal number"},
      {"t,r\n0,1junk\n", "t3.csv:2: r = \"1junk\" is not a finite decimal number"},
      {"t,r\n1,2,99\n", "t4.csv:2: expected two fields t,r"},
      {"t,r\n0x1,2\n", "t5.csv:2: t = \"0x1\" is not a finite decimal number"},
      {"t,r\nt,r\n", "t6.csv:2: t = \"t\" is not a finite decimal number"}};
  for (size_t i = 0; i < tables.size(); ++i) {
    const std::string file = tmp / ("t" + std::to_string(i + 1) + ".csv");
    std::ofstream(file) << tables[i].first;
    cases.push_back({"simulate --controller desired --horizon 2 --command " + file,
                     "--command: " + file.substr(0, file.size() - 6) + tables[i].second});
  }
  ExpectRefused(tmp, cases);
  // A header and spaces around the fields are fine.
  const std::string ok = tmp / "ok.csv";
  std::ofstream(ok) << "t, r\n0, 0\n1 ,1\n";
  const auto r = RunCli("simulate --config " + PaperConfigPath() +
                        " --controller desired --horizon 2 --no-plot --command " + ok + " --out " +
                        tmp / "ok");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

// An --out that cannot be created is refused by name before any work (it was once exit 1 after
// the runs), and a step switch past the horizon has no effect however far past it is.
TEST(BadInput, AnOutThatCannotBeCreatedIsRefusedBeforeTheWork) {
  TempDir tmp("bad-out");
  const std::string file = tmp / "regular";
  std::ofstream(file) << "x";
  for (const std::string sub : {"simulate --horizon 2", "map --axis plant.lambda=0.5,1",
                                "montecarlo --samples 2 --controllers baseline"}) {
    const auto r =
        RunCli(sub + " --config " + PaperConfigPath() + " --no-plot --out " + file + "/sub/dir");
    EXPECT_EQ(r.exit_code, 2) << sub << ": " << r.output;
    EXPECT_NE(r.output.find("--out: \"" + file + "/sub/dir\" cannot be created: \"" + file +
                            "\" is not a directory"),
              std::string::npos)
        << r.output;
    EXPECT_EQ(Lines(r.output), 1u) << r.output;
  }
  for (const std::string t : {"100", "1e18", "1e300"}) {
    const std::string out = tmp / ("far" + t);
    const auto r = RunCli("simulate --config " + PaperConfigPath() +
                          " --controller desired --horizon 2 --no-plot --command steps:" + t +
                          "=5 --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string csv = testing::ReadText(out + "/timeseries.csv");
    EXPECT_EQ(csv.find(",5,"), std::string::npos) << t;
    const Json s = ReadJsonFile(out + "/summary.json");
    EXPECT_EQ(s["desired"]["status"], "ok") << t;
  }
}

TEST(BadInput, ReproduceChecksEveryStageBeforeTheFirst) {
  TempDir tmp("bad-reproduce");
  // These once failed only when their stage ran, after 15 s of tuning and 11 directories.
  ExpectRefused(
      tmp, {{"reproduce --set frf.overlap=2", "frf.overlap = 2 violates"},
            {"reproduce --set tuner.mutation_eta=-1",
             "tuner.mutation_eta = -1 violates tuner.mutation_eta >= 0 (with profile"},
            {"reproduce --set 'baseline.ky=[1e3,1e3,-1e3]'", "baseline.ky: the desired"},
            {"reproduce --set map.after_step=-1", "map.after_step"},
            // Once cast to an int unchecked (undefined behaviour, which the sanitizer job reports).
            {"reproduce --profile quick --set "
             "'report.profiles.quick.malpha_mq_points=[1e300,5]'",
             "report.profiles.quick.malpha_mq_points = " + FormatNumber(1e300) + " violates"}});
}

// Results, not errors: exit 0 with the documented state.
TEST(BadInput, ADivergingDesiredLoopIsAResultStatus) {
  TempDir tmp("desired-diverges");
  const std::string out = tmp / "sim";
  const auto r = RunCli("simulate --config " + PaperConfigPath() +
                        " --controller baseline --set 'baseline.ky=[1e3,1e3,-1e3]' --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json s = ReadJsonFile(out + "/summary.json");
  EXPECT_EQ(s["desired"]["status"], "diverged") << s.dump();
  EXPECT_TRUE(s["tracking_cost"].is_null()) << s.dump();
  EXPECT_EQ(s["status"], "diverged");
  EXPECT_NE(r.output.find("no tracking cost: the desired loop diverged"), std::string::npos);
}

TEST(BadInput, AnL1NormThatNeedsTooManyStepsStopsAtItsCapNotConverged) {
  TempDir tmp("l1-cap");
  const std::string out = tmp / "l1";
  // k = 1e6 rad/s: a 1e-7 s grid; once more than 300 s, now the step cap ends each norm.
  const auto r = RunCli("l1cond --config " + PaperConfigPath() +
                        " --set l1.k=1e6 --max-steps 200000 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(out + "/l1cond.json");
  EXPECT_FALSE(j["H_l1"].is_null());
  bool any_capped = false;
  for (const auto& c : j["cases"]) {
    for (const char* norm : {"G_l1", "C_minus_1_l1"}) {
      EXPECT_LE(c[norm]["steps"].get<long>(), 200000) << c.dump();
      if (!c[norm]["converged"].get<bool>()) any_capped = true;
    }
  }
  EXPECT_TRUE(any_capped) << "no norm reached the cap: the check is vacuous";
  EXPECT_NE(r.output.find("NO"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace adaptune
