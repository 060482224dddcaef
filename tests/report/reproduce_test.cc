// adaptune reproduce / report end to end: the quick profile produces every file the
// report links, the page renders in headless Chromium (every figure decoded with a size, every
// table with rows), `report --in` rebuilds the same bytes, and bad input is refused by name
// before anything is written.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "adaptune/src/controllers/registry.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::CiProfile;
using testing::PaperConfigPath;
using testing::ReadText;
using testing::RunCli;
using testing::TempDir;

size_t Count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
  return n;
}

// The quick profile as configured; in CI smaller budgets and grids (every stage still runs and
// writes every file the report links).
std::string ReproduceArgs(const std::string& out) {
  std::string a = "reproduce --config " + PaperConfigPath() +
                  " --profile quick --threads 2 --set report.paper.table4.baseline=1.21"
                  " --set report.paper.table4.mrac=0.33 --set report.paper.table4.l1=0.33 --out " +
                  out;
  if (CiProfile())
    a += " --set report.profiles.quick.population=6 --set report.profiles.quick.max_generations=2"
         " --set report.profiles.quick.malpha_mq_points=[5,5]"
         " --set report.profiles.quick.lambda_points=5"
         " --set report.profiles.quick.montecarlo_samples=40"
         " --set montecarlo.worst_case.population=6 --set montecarlo.worst_case.max_generations=2"
         " --set montecarlo.worst_case.polish_evaluations=10";
  return a;
}

std::string Chromium() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return "";
}

std::string RunCapture(const std::string& cmd) {
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  if (!pipe) return out;
  char buf[65536];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  pclose(pipe);
  return out;
}

TEST(Reproduce, QuickProfileEndToEndRendersInChromiumAndReportRebuildsSameBytes) {
  TempDir tmp("reproduce");
  const std::string out = tmp / "run";
  // A relative --out (the README's own form), run in the temporary directory: every stage's
  // log must land in run/logs (it once went nowhere: the stage changed directory first).
  std::vector<std::string> args;
  {
    std::istringstream words(ReproduceArgs("run"));
    for (std::string w; words >> w;) args.push_back(w);
  }
  const auto run = testing::RunArgv(args, tmp.str());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_FALSE(fs::exists(out + ".incomplete")) << "renamed into place when complete";
  // Every tunable registered controller is tuned (2 seeds each in the quick profile); stages:
  // the tunings, merge, the baseline's and each tuned controller's margins and history, MRAC
  // at L1's gains, analytic margins, two maps, frf, hq, l1cond, equivalence, montecarlo, the
  // worst case of the baseline and of each tuned controller, pareto and the report.
  std::vector<std::string> tuned;
  for (ControllerKind k : TunableControllers()) tuned.push_back(Name(k));
  const size_t stages = 5 * tuned.size() + 15;
  // Progress on stderr: every stage announced as k/n.
  const std::string n = std::to_string(stages);
  EXPECT_NE(run.output.find("[reproduce 1/" + n), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("[reproduce " + n + "/" + n), std::string::npos) << run.output;

  // pipeline.json: every stage with its command line, exit code 0 and a wall time.
  const Json pipeline = ReadJsonFile(out + "/pipeline.json");
  ASSERT_EQ(pipeline["stages"].size(), stages);
  EXPECT_EQ(pipeline["tuned"], Json(tuned));
  std::set<std::string> names;
  for (const auto& s : pipeline["stages"]) {
    names.insert(s["name"].get<std::string>());
    if (!s["stdout_log"].get<std::string>().empty()) {
      const std::string log = out + "/" + s["stdout_log"].get<std::string>();
      EXPECT_TRUE(fs::is_regular_file(log)) << log;
      EXPECT_FALSE(ReadText(log).empty()) << log << ": every stage prints what it wrote";
    }
    EXPECT_EQ(s["exit_code"], 0) << s.dump();
    EXPECT_GE(s["wall_time_s"].get<double>(), 0.0);
    EXPECT_FALSE(s["command"].get<std::string>().empty());
  }
  std::vector<std::string> expected{"merge",      "tdm_baseline", "cost_mrac_at_l1_gains",
                                    "margins",    "sim_baseline", "map_malpha_mq",
                                    "map_lambda", "frf",          "hq",
                                    "l1cond",     "equivalence",  "pareto",
                                    "report",     "montecarlo",   "worstcase_baseline"};
  for (const auto& k : tuned)
    for (const std::string& stage :
         {"tune_" + k + "_seed1", "tune_" + k + "_seed2", "tdm_" + k, "sim_" + k, "worstcase_" + k})
      expected.push_back(stage);
  for (const auto& e : expected) EXPECT_TRUE(names.count(e)) << e;
  EXPECT_EQ(pipeline["seed"], "1");
  EXPECT_EQ(pipeline["seeds"], Json({"1", "2"}));

  // Every result JSON of the directory carries format, version, provenance and timing (the
  // case files config.json, tuned.json, tuned_config.json and mrac_at_l1_gains.json are not
  // results; the checkpoints are a run's state).
  for (const auto& e : fs::recursive_directory_iterator(out)) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() != ".json" || name == "config.json" || name == "tuned.json" ||
        name == "tuned_config.json" || name == "mrac_at_l1_gains.json" || name == "checkpoint.json")
      continue;
    const Json j = ReadJsonFile(e.path().string());
    for (const char* k : {"format", "version", "provenance", "timing"})
      EXPECT_TRUE(j.contains(k)) << e.path() << " lacks " << k;
    EXPECT_TRUE(j.contains("timing") && j["timing"].contains("wall_time_s")) << e.path();
  }
  // Same seeds and budget for both controllers; every seed's best verified on the 2 ms grid.
  const Json seeds = ReadJsonFile(out + "/seeds.json");
  for (const char* s : {"1", "2"}) {
    const Json tm = ReadJsonFile(out + "/tune_mrac_seed" + s + "/result.json");
    const Json tl = ReadJsonFile(out + "/tune_l1_seed" + s + "/result.json");
    EXPECT_EQ(tm["seed"], tl["seed"]);
    EXPECT_EQ(tm["seed"].get<long>(), std::stol(s));
    EXPECT_EQ(tm["options"]["population"], tl["options"]["population"]);
    EXPECT_EQ(tm["options"]["max_generations"], tl["options"]["max_generations"]);
    for (const Json* r : {&tm, &tl}) {  // the paper's pair: a feasible, verified best
      EXPECT_EQ((*r)["verification"]["grid_s"], 0.002);
      EXPECT_TRUE((*r)["verification"]["passed"].get<bool>()) << (*r)["verification"].dump();
      EXPECT_GE((*r)["verification"]["runs"].get<int>(), 151);
      EXPECT_TRUE((*r)["best"]["hq_delay_margin_s"].contains("level_2"));
    }
  }
  // The merged config carries each controller's chosen seed's gains.
  const Json merged = ReadJsonFile(out + "/tuned_config.json");
  const std::string cm = seeds["controllers"]["mrac"]["chosen_seed"];
  const std::string cl = seeds["controllers"]["l1"]["chosen_seed"];
  const Json tm = ReadJsonFile(out + "/tune_mrac_seed" + cm + "/result.json");
  const Json tl = ReadJsonFile(out + "/tune_l1_seed" + cl + "/result.json");
  EXPECT_EQ(merged["mrac"]["gamma"][0].get<double>(),
            tm["best"]["parameters"]["G_nz"].get<double>());
  EXPECT_EQ(merged["l1"]["k"].get<double>(), tl["best"]["parameters"]["k"].get<double>());
  for (const auto& k : tuned) {
    const Json& c = seeds["controllers"][k];
    ASSERT_EQ(c["runs"].size(), 2u);
    // Verified implies feasible by the screen.
    for (const auto& r : c["runs"])
      if (r["verified"].get<bool>()) {
        EXPECT_TRUE(r["feasible"].get<bool>()) << k;
      }
    double lowest = 1e300;
    for (const auto& r : c["runs"]) lowest = std::min(lowest, r["J"].get<double>());
    EXPECT_EQ(c["statistics"]["J"]["min"].get<double>(), lowest);
    EXPECT_EQ(c["statistics"]["J"]["count"], 2);
  }
  // The rank test over 2 + 2 seeds cannot reach 5 % (smallest two-sided p = 1/3).
  const Json& rt = seeds["rank_test"];
  EXPECT_EQ(rt["method"], "exact");
  EXPECT_GE(rt["p_value"].get<double>(), 1.0 / 3.0 - 1e-12);
  EXPECT_EQ(rt["verdict"], "no significant difference at the 5 % level");

  EXPECT_EQ(seeds["rank_tests"].size(), tuned.size() * (tuned.size() - 1) / 2);
  // The tuned controllers' strips: every delay of the 2 ms grid up to the requirement stable
  // (for MRAC and L1, whose bests are verified; the others' strips exist).
  for (const auto& k : tuned) {
    const Json t = ReadJsonFile(out + "/tdm_" + k + "/tdm.json");
    const std::string csv = ReadText(out + "/tdm_" + k + "/strip.csv");
    EXPECT_EQ(csv.substr(0, csv.find('\n')), "tau_s,stable,diverged,peak_first_g,peak_last_g");
    EXPECT_EQ(t["strip"]["points"], 301);
    std::stringstream ss(csv.substr(csv.find('\n') + 1));
    int rows = 0;
    for (std::string line; std::getline(ss, line); ++rows) {
      const double tau = std::stod(line.substr(0, line.find(',')));
      const bool stable = line[line.find(',') + 1] == '1';
      if (tau <= 0.3 + 1e-12 && (k == "mrac" || k == "l1")) {
        EXPECT_TRUE(stable) << k << " unstable at " << tau;
      }
    }
    EXPECT_EQ(rows, 301);
    EXPECT_TRUE(t["hq_delay_margin_s"].is_object());
  }

  // Known answers that do not depend on the tuning: the baseline margin (analytic 1.185 s,
  // case version 2 within 3 ms) and the equivalence checks.
  const Json tdm = ReadJsonFile(out + "/tdm_baseline/tdm.json");
  EXPECT_NEAR(tdm["time_delay_margin_s"].get<double>(), 1.185, 0.003);
  const Json eq = ReadJsonFile(out + "/equivalence/equivalence.json");
  ASSERT_EQ(eq["checks"].size(), 3u);
  EXPECT_TRUE(eq["all_hold"].get<bool>()) << eq["checks"].dump();
  EXPECT_LT(eq["checks"][0]["max_abs_difference"]["nz"].get<double>(), 1e-10);
  EXPECT_LT(eq["checks"][1]["max_abs_difference"]["nz"].get<double>(), 1e-9);
  EXPECT_GT(eq["checks"][2]["max_abs_difference"]["nz"].get<double>(), 1e-4);

  // Every file the Markdown links and every figure the HTML embeds exists.
  const std::string md = ReadText(out + "/report.md");
  const std::string html = ReadText(out + "/report.html");
  const std::regex md_link(R"re(\]\(([^)]+)\))re");
  size_t md_links = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), md_link); it != std::sregex_iterator();
       ++it, ++md_links)
    EXPECT_TRUE(fs::is_regular_file(out + "/" + (*it)[1].str())) << (*it)[1].str();
  const std::regex data_file(R"re(data-file="([^"]+)")re");
  size_t embedded = 0;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), data_file);
       it != std::sregex_iterator(); ++it, ++embedded)
    EXPECT_TRUE(fs::is_regular_file(out + "/" + (*it)[1].str())) << (*it)[1].str();
  // Bode, a convergence figure and a strip per tuned controller, 4 histories, the maps' SVG
  // figures (a level map per mapped controller, the lambda metrics), 2 frequency-response
  // figures, the CAP and bandwidth charts and the LOES fits, the trade-off fronts.
  size_t map_figures = 0;
  for (const char* m : {"map_malpha_mq", "map_lambda"}) {
    const Json map = ReadJsonFile(out + "/" + m + "/map.json");
    for (const auto& f : map["figures"]) map_figures += f.get<std::string>().ends_with(".svg");
  }
  // ... + the Monte Carlo level fractions (montecarlo/levels.svg).
  EXPECT_EQ(embedded, 1 + 2 * tuned.size() + 4 + map_figures + 2 + 3 + 1 + 1);
  // The trade-off section: one front per tuned controller, each compared with tune's optimum.
  EXPECT_NE(md.find("9b. Trade-off"), std::string::npos);
  EXPECT_NE(md.find("5b. Dispersed robustness"), std::string::npos);
  EXPECT_NE(md.find("5c. Worst case"), std::string::npos);
  EXPECT_NE(md.find("montecarlo/levels.svg"), std::string::npos);
  const Json fronts = ReadJsonFile(out + "/pareto/front.json");
  ASSERT_EQ(fronts["fronts"].size(), tuned.size());
  for (const auto& f : fronts["fronts"]) {
    EXPECT_GE(f["points"].get<int>(), 1);
    EXPECT_TRUE(f.contains("consistency_with_tune")) << f.dump();
  }
  EXPECT_EQ(md_links, embedded);
  // Self-contained: no resource fetched from anywhere.
  EXPECT_EQ(Count(html, "src=\"http"), 0u);
  EXPECT_EQ(Count(html, "href=\"http"), 0u);
  EXPECT_EQ(Count(html, "<img src=\"data:image/"), embedded);
  // Every section the issue lists, and the paper's Table 4 next to ours.
  for (const char* h : {"1. The case", "Table 3 analogue", "Over the GA seeds", "Mann-Whitney",
                        "What hedging does here", "What hedging buys", "MRAC without hedging",
                        "HQ delay margin", "Table 4 analogue", "Figs. 5-9", "Figs. 12-13",
                        "Figs. 10-11", "HQ criteria of MIL-STD-1797A", "L1 stability condition",
                        "equivalence checks", "Where MRAC and L1 differ", "Provenance"})
    EXPECT_NE(html.find(h), std::string::npos) << h;
  // The paper's values come from the config's report.paper (the run sets them to values of
  // its own, so a number written into the code would not match).
  EXPECT_NE(html.find("<td>1.21 s</td>"), std::string::npos);
  EXPECT_NE(html.find("<td>0.33 s</td>"), std::string::npos);
  EXPECT_NE(html.find("paper 1.21 s"), std::string::npos);
  // (Measured values may read 1.19 s by chance, e.g. a phase delay: only the places where the
  // paper's value is quoted must not.)
  EXPECT_EQ(html.find("paper 1.19 s"), std::string::npos);
  EXPECT_EQ(html.find("<td>1.19 s</td>"), std::string::npos);

  // report --in rebuilds the same page from the same results, byte for byte.
  const auto again = RunCli("report --in " + out);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(ReadText(out + "/report.html") == html) << "report.html differs after report --in";
  EXPECT_TRUE(ReadText(out + "/report.md") == md) << "report.md differs after report --in";
  // report --in on a copy whose name holds shell and gnuplot syntax (quotes, ';', both kinds of
  // command substitution, a macro, a space, a newline), run without a shell: the same figures,
  // byte for byte, and no command run from the name.
  {
    const std::string hostile = tmp / "r;b'c\"d $(touch PWNED1) `touch PWNED2` @x\nz";
    fs::copy(out, hostile, fs::copy_options::recursive);
    fs::remove_all(fs::path(hostile) / "figures");
    const std::string cwd = tmp / "cwd";
    fs::create_directories(cwd);
    const auto r = testing::RunArgv({"report", "--in", hostile}, cwd);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    size_t figures = 0;
    for (const auto& e : fs::directory_iterator(fs::path(out) / "figures")) {
      const fs::path copy = fs::path(hostile) / "figures" / e.path().filename();
      EXPECT_TRUE(ReadText(copy) == ReadText(e.path())) << copy << " differs from " << e.path();
      ++figures;
    }
    EXPECT_EQ(figures, 4u);
    for (const auto& e : fs::recursive_directory_iterator(tmp.str()))
      EXPECT_NE(e.path().filename().string().rfind("PWNED", 0), 0u) << e.path();
    fs::remove_all(hostile);
  }
  // report --in takes the directory's lock: while another process holds it, exit 2.
  {
    const std::string lock = out + "/.adaptune.lock";
    const int fd = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    ASSERT_GE(fd, 0);
    ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
    const auto busy = RunCli("report --in " + out);
    close(fd);
    EXPECT_EQ(busy.exit_code, 2) << busy.output;
    EXPECT_NE(busy.output.find("is being written by another adaptune process"), std::string::npos)
        << busy.output;
    EXPECT_TRUE(ReadText(out + "/report.html") == html) << "report.html touched while locked";
  }
  // Result files are read through typed readers: a key missing or of the wrong type, a CSV
  // column missing or a cell that is not a number is exit 2 naming the file and the key, and
  // nothing is drawn or written (every file is checked before the first figure).
  {
    struct Damage {
      std::string file, expect;
      std::function<void(const std::string&)> edit;
    };
    const auto json_edit = [](std::function<void(Json&)> f) {
      return [f](const std::string& path) {
        Json j = ReadJsonFile(path);
        f(j);
        std::ofstream(path) << j.dump(1);
      };
    };
    const std::vector<Damage> cases{
        {"tdm_l1/tdm.json", "--in: tdm_l1/tdm.json: strip.unstable_intervals_s is missing",
         json_edit([](Json& j) { j["strip"].erase("unstable_intervals_s"); })},
        {"seeds.json", "--in: seeds.json: rank_test.verdict is not a string",
         json_edit([](Json& j) { j["rank_test"]["verdict"] = 3; })},
        {"seeds.json", "--in: seeds.json: controllers.l1 is missing",
         json_edit([](Json& j) { j["controllers"].erase("l1"); })},
        {"frf/frf.json", "--in: frf/frf.json: controllers has no entry for controller mrac",
         json_edit([](Json& j) {
           Json keep = Json::array();
           for (const auto& c : j["controllers"])
             if (c["controller"] != "mrac") keep.push_back(c);
           j["controllers"] = keep;
         })},
        {"hq/hq.json", "--in: hq/hq.json: controllers.l1.criteria.cap.level_name is missing",
         json_edit([](Json& j) { j["controllers"]["l1"]["criteria"]["cap"].erase("level_name"); })},
        {"equivalence/equivalence.json", "--in: equivalence/equivalence.json: checks[0].holds",
         json_edit([](Json& j) { j["checks"][0].erase("holds"); })},
        // A format this version does not write is refused, in required and optional files.
        {"seeds.json", "--in: seeds.json has format adaptune-seeds-99, not adaptune-seeds-2",
         json_edit([](Json& j) { j["format"] = "adaptune-seeds-99"; })},
        {"tune_mrac_seed1/result.json",
         "--in: tune_mrac_seed1/result.json has format (none), not adaptune-tune-result-1",
         json_edit([](Json& j) { j.erase("format"); })},
        {"montecarlo/summary.json",
         "--in: montecarlo/summary.json has format adaptune-bogus-1, not adaptune-montecarlo-1",
         json_edit([](Json& j) { j["format"] = "adaptune-bogus-1"; })},
        {"worstcase_l1/worstcase.json",
         "--in: worstcase_l1/worstcase.json has format adaptune-worstcase-0, not "
         "adaptune-worstcase-1",
         json_edit([](Json& j) { j["format"] = "adaptune-worstcase-0"; })},
        {"sim_l1/timeseries.csv", "--in: sim_l1/timeseries.csv has no column eta_rate",
         [](const std::string& path) {
           std::string t = ReadText(path);
           t.replace(t.find("eta_rate"), 8, "eta_rat_");
           std::ofstream(path) << t;
         }},
        {"sim_mrac/timeseries.csv", "--in: sim_mrac/timeseries.csv line 3, column t: 'x' is not",
         [](const std::string& path) {
           std::string t = ReadText(path);
           const size_t line3 = t.find('\n', t.find('\n') + 1) + 1;
           t.replace(line3, t.find(',', line3) - line3, "x");
           std::ofstream(path) << t;
         }}};
    for (const auto& c : cases) {
      const std::string bad = tmp / "damaged";
      fs::remove_all(bad);
      fs::copy(out, bad, fs::copy_options::recursive);
      fs::remove_all(fs::path(bad) / "figures");
      fs::remove(fs::path(bad) / "report.html");
      fs::remove(fs::path(bad) / "report.md");
      c.edit(bad + "/" + c.file);
      const auto r = RunCli("report --in " + bad);
      EXPECT_EQ(r.exit_code, 2) << c.file << ": " << r.output;
      EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.expect << "\n" << r.output;
      EXPECT_FALSE(fs::exists(fs::path(bad) / "report.html")) << c.expect;
      EXPECT_FALSE(fs::exists(fs::path(bad) / "figures")) << c.expect;
    }
  }
  // Headless Chromium: the page's own script marks every image and table.
  const std::string chromium = Chromium();
  if (chromium.empty())
    GTEST_SKIP() << "chromium not installed (ADAPTUNE_WITH_BROWSER=1 bash "
                    "scripts/install-deps.sh installs it; CI does): the render check is skipped";
  TempDir profile("chromium-profile");
  const std::string dom =
      RunCapture("timeout 120 " + chromium +
                 " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                 "--disable-background-networking --disable-component-update --disable-sync "
                 "--user-data-dir=" +
                 profile.str() + " --virtual-time-budget=10000 --dump-dom file://" + out +
                 "/report.html 2>/dev/null");
  const size_t images = Count(html, "<img ");
  const size_t tables = Count(html, "<table>");
  ASSERT_GT(tables, 10u);
  const std::string expect =
      "data-check=\"images=" + std::to_string(images) + " loaded=" + std::to_string(images) +
      " tables=" + std::to_string(tables) + " with_rows=" + std::to_string(tables) + "\"";
  EXPECT_NE(dom.find(expect), std::string::npos)
      << "expected " << expect << " in the DOM; got "
      << (dom.find("data-check") == std::string::npos
              ? std::string("no data-check (") + std::to_string(dom.size()) + " bytes)"
              : dom.substr(dom.find("data-check"), 120));
  EXPECT_EQ(Count(dom, "data-loaded=\"yes\""), images);
  EXPECT_EQ(Count(dom, "data-loaded=\"no\""), 0u);
  EXPECT_EQ(Count(dom, "data-rows=\"0\""), 0u);
}

TEST(Report, RefusesADirectoryThatIsNotAReproduceOutput) {
  TempDir tmp("report-bad");
  auto r = RunCli("report --in " + tmp / "missing");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--in: " + tmp / "missing" + " is not a directory"), std::string::npos)
      << r.output;
  r = RunCli("report --in " + tmp.str());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("lacks pipeline.json"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(tmp / "report.html"));
}

TEST(Reproduce, BadProfileOrSeedIsRefusedByNameBeforeWriting) {
  TempDir tmp("reproduce-bad");
  const std::string base = "reproduce --config " + PaperConfigPath() + " --out " + tmp / "out";
  auto r = RunCli(base + " --profile nosuch");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("report.profiles.nosuch"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("the config defines full, quick"), std::string::npos) << r.output;
  r = RunCli(base + " --set report.profiles.quick.population=2");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("report.profiles.quick.population = 2 violates population >= 4"),
            std::string::npos)
      << r.output;
  r = RunCli(base + " --set report.profiles.quick.malpha_mq_points=[5]");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("report.profiles.quick.malpha_mq_points"), std::string::npos) << r.output;
  r = RunCli(base + " --set report.profiles.quick.strip=0:0.6");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("report.profiles.quick.strip"), std::string::npos) << r.output;
  r = RunCli(base + " --set report.seeds=0");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunCli(base + " --set report.profiles.quick.seeds=0");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("report.profiles.quick.seeds = 0 violates"), std::string::npos)
      << r.output;
  r = RunCli(base + " --seed 99999999999999999");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  {
    Json j = testing::PaperJson();
    j["report"]["controllers"] = {"mrac", "baseline"};
    const std::string cfg = testing::WriteJson(tmp, "no-gains.json", j);
    r = RunCli("reproduce --config " + cfg + " --out " + tmp / "out");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("report.controllers[1]: baseline has no tunable gains"),
              std::string::npos)
        << r.output;
    j["report"]["controllers"] = {"mrac", "mrac_nohedge"};
    r = RunCli("reproduce --config " + testing::WriteJson(tmp, "no-l1.json", j) + " --out " +
               tmp / "out");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("report.controllers: must include mrac and l1"), std::string::npos)
        << r.output;
  }
  r = RunCli(base + " --seed abc");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--seed"), std::string::npos) << r.output;
  // The report section is read strictly, and the pareto stage's section is checked before the
  // first stage, with the profile's budget.
  for (const auto& [set, expect] : std::vector<std::pair<std::string, std::string>>{
           {"report.bogus=1", "report.bogus: unknown key"},
           {"report.default_profil=\"full\"", "report.default_profil: unknown key"},
           {"report.default_profile=5", "report.default_profile: expected a string"},
           {"report.default_profile=\"nope\"",
            "report.default_profile: \"nope\" is not a profile of report.profiles"},
           {"report.paper=5", "report.paper: expected an object"},
           {"report.paper.table4.pid=0.3", "report.paper.table4.pid"},
           {"report.paper.table3.mrac.G_nz=\"x\"", "report.paper.table3.mrac.G_nz"},
           {"report.profiles.full.population=1", "report.profiles.full.population = 1 violates"},
           {"pareto.crossover_probability=2",
            "pareto.crossover_probability = 2 violates 0 <= pareto.crossover_probability <= 1 "
            "(with profile quick)"}}) {
    r = testing::RunArgv(
        {"reproduce", "--config", PaperConfigPath(), "--out", tmp / "out", "--set", set});
    EXPECT_EQ(r.exit_code, 2) << set << ": " << r.output;
    EXPECT_NE(r.output.find(expect), std::string::npos) << set << ": " << r.output;
  }
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(Equivalence, ThreeChecksOfModelSection8HoldWithMeasuredDifferences) {
  TempDir tmp("equivalence");
  const auto r = RunCli("equivalence --config " + PaperConfigPath() + " --out " + tmp / "eq");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json j = ReadJsonFile(tmp / "eq/equivalence.json");
  ASSERT_EQ(j["checks"].size(), 3u);
  const Json& c1 = j["checks"][0];
  const Json& c2 = j["checks"][1];
  const Json& c3 = j["checks"][2];
  EXPECT_EQ(c1["id"], "8.1");
  EXPECT_LT(c1["max_abs_difference"]["nz"].get<double>(), 1e-10);
  EXPECT_GT(c1["activity"]["max_abs_theta_nz"].get<double>(), 1e-5);
  EXPECT_LT(c2["max_abs_difference"]["nz"].get<double>(), 1e-9);
  EXPECT_LT(c2["max_abs_difference"]["u_c"].get<double>(), 1e-11);
  EXPECT_GT(c3["max_abs_difference"]["nz"].get<double>(), 1e-4);
  EXPECT_GT(c3["activity"]["lambda_hat_max"].get<double>() -
                c3["activity"]["lambda_hat_min"].get<double>(),
            0.05);
  EXPECT_GT(c3["bandwidth_check"]["samples"].get<int>(), 50);
  EXPECT_LT(c3["bandwidth_check"]["max_relative_error"].get<double>(), 2e-3);
  EXPECT_TRUE(j["all_hold"].get<bool>());
  EXPECT_TRUE(j.contains("provenance"));
  // The checks' gains come from the config's equivalence section.
  const auto own = RunCli("equivalence --config " + PaperConfigPath() +
                          " --set equivalence.gamma=[3e-6,1e-6,1e-6] --set "
                          "equivalence.plant_lambda=0.4 --out " +
                          tmp / "own");
  ASSERT_EQ(own.exit_code, 0) << own.output;
  const Json o = ReadJsonFile(tmp / "own/equivalence.json");
  EXPECT_NE(o["checks"][0]["setup"].get<std::string>().find("Gamma = diag(3e-06, 1e-06, 1e-06)"),
            std::string::npos)
      << o["checks"][0]["setup"];
  EXPECT_NE(o["checks"][2]["setup"].get<std::string>().find("plant.lambda = 0.4"),
            std::string::npos);
  EXPECT_NE(o["checks"][0]["max_abs_difference"]["theta_nz"],
            j["checks"][0]["max_abs_difference"]["theta_nz"]);
  const auto one = RunCli("equivalence --config " + PaperConfigPath() +
                          " --set equivalence.plant_lambda=1 --out " + tmp / "one");
  EXPECT_EQ(one.exit_code, 2) << one.output;
  EXPECT_NE(one.output.find("equivalence.plant_lambda = 1 violates"), std::string::npos)
      << one.output;
  EXPECT_FALSE(fs::exists(tmp / "one"));
  // A bad horizon is refused by name and writes nothing.
  const auto bad =
      RunCli("equivalence --config " + PaperConfigPath() + " --horizon 0 --out " + tmp / "bad");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--horizon"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(tmp / "bad"));
}

}  // namespace
}  // namespace adaptune
