// adaptune reproduce: the paper's whole study as a pipeline of the other subcommands, each run
// as a child process of this executable with explicit arguments in its own subdirectory, then
// the report (docs/model.md).
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/evaluators/hq_criteria.h"
#include "adaptune/evaluators/monte_carlo.h"
#include "adaptune/evaluators/rank_test.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/evaluators/time_delay_margin.h"
#include "adaptune/evaluators/tracking_cost.h"
#include "adaptune/report/interrupt.h"
#include "adaptune/report/report_page.h"
#include "adaptune/src/json_reader.h"
#include "adaptune/src/simulator.h"
#include "adaptune/tuner/checkpoint.h"
#include "adaptune/tuner/pareto.h"
#include "adaptune/tuner/tune.h"
#include "adaptune/tuner/worst_case.h"
#include "adaptune/version.h"
#include "app/common.h"

namespace adaptune::cli {

// The file that marks a directory reproduce made (and may clear or replace).
constexpr const char* kReproduceMarker = ".adaptune-reproduce";
namespace fs = std::filesystem;
namespace {

struct ReproduceOptions {
  CaseOptions c;
  std::string out;
  std::string profile;
  std::string seed;
  int threads = 0;
  CommonFlags f;
};

/// One profile of the `report` section: the budget of every stage.
struct ReproduceProfile {
  int population = 0;
  int max_generations = 0;
  int max_stall_generations = 0;
  std::vector<int> malpha_mq_points;  // points of each axis of map.grids.malpha_mq
  int lambda_points = 0;              // points of map.grids.lambda's axis
  std::vector<double> frf_windows_s;  // empty: the config's frf.windows_s
  int seeds = 5;                      // GA seeds per controller (seed, seed + 1, ...)
  std::string strip = "0:0.6:301";    // the tuned controllers' stability strip (tdm --strip)
  int pareto_population = 0;          // the pareto stage's; 0: the config's pareto section
  int pareto_max_generations = -1;    // -1: the config's pareto section
  long montecarlo_samples = 0;        // the montecarlo stage's; 0: montecarlo.samples
  int worstcase_grid_points = 0;      // the worst-case grid's; 0: montecarlo.worst_case's
};

ReproduceProfile ParseProfile(const Json& report, const std::string& name) {
  JsonReader r(report, "report");
  JsonReader profiles = r.Object("profiles");
  RequireThat(
      profiles.Has(name), profiles.PathOf(name),
      "no such profile (--profile " + name + "); the config defines " + [&] {
        std::string names;
        for (const auto& [k, v] : report["profiles"].items())
          names += (names.empty() ? "" : ", ") + k;
        return names;
      }());
  JsonReader p = profiles.Object(name);
  ReproduceProfile out;
  out.population = p.Integer("population");
  Require(out.population >= 4, p.PathOf("population"), out.population, "population >= 4");
  out.max_generations = p.Integer("max_generations");
  Require(out.max_generations >= 1, p.PathOf("max_generations"), out.max_generations,
          "max_generations >= 1");
  out.max_stall_generations = p.Integer("max_stall_generations");
  Require(out.max_stall_generations >= 0, p.PathOf("max_stall_generations"),
          out.max_stall_generations, "max_stall_generations >= 0");
  for (double v : p.Numbers("malpha_mq_points", 2)) {
    Require(v >= 2 && v <= 1000000 && v == std::floor(v), p.PathOf("malpha_mq_points"), v,
            "whole numbers of points in [2, 1000000]");
    out.malpha_mq_points.push_back(static_cast<int>(v));
  }
  out.lambda_points = p.Integer("lambda_points");
  Require(out.lambda_points >= 2, p.PathOf("lambda_points"), out.lambda_points,
          "lambda_points >= 2");
  if (p.Has("frf_windows_s")) out.frf_windows_s = p.Numbers("frf_windows_s");
  // Seeds: the profile's, else report.seeds, else 5.
  const auto read_seeds = [](JsonReader& rd, const std::string& key) {
    const double v = rd.Number(key);
    Require(v >= 1 && v <= 1000 && v == std::floor(v), rd.PathOf(key), v,
            "a whole number in [1, 1000]");
    return static_cast<int>(v);
  };
  if (r.Has("seeds")) out.seeds = read_seeds(r, "seeds");
  if (p.Has("seeds")) out.seeds = read_seeds(p, "seeds");
  if (p.Has("strip")) out.strip = p.String("strip");
  if (p.Has("pareto_population")) {
    out.pareto_population = p.Integer("pareto_population");
    Require(out.pareto_population >= 4, p.PathOf("pareto_population"), out.pareto_population,
            "pareto_population >= 4");
  }
  if (p.Has("pareto_max_generations")) {
    out.pareto_max_generations = p.Integer("pareto_max_generations");
    Require(out.pareto_max_generations >= 0, p.PathOf("pareto_max_generations"),
            out.pareto_max_generations, "pareto_max_generations >= 0");
  }
  if (p.Has("montecarlo_samples")) {
    const double v = p.Number("montecarlo_samples");
    Require(v >= 1 && v <= 1e9 && v == std::floor(v), p.PathOf("montecarlo_samples"), v,
            "a whole number in [1, 1e9]");
    out.montecarlo_samples = static_cast<long>(v);
  }
  if (p.Has("worstcase_grid_points")) {
    out.worstcase_grid_points = p.Integer("worstcase_grid_points");
    Require(out.worstcase_grid_points >= 2 && out.worstcase_grid_points <= 1000,
            p.PathOf("worstcase_grid_points"), out.worstcase_grid_points,
            "2 <= worstcase_grid_points <= 1000");
  }
  p.Finish();
  return out;
}

std::string DefaultProfile(const Json& report) {
  if (report.contains("default_profile") && report["default_profile"].is_string())
    return report["default_profile"].get<std::string>();
  return "quick";
}

// The whole `report` section, strictly (configs/README.md): `default_profile` names a profile,
// every profile parses, `paper` holds only table3.<controller>.<parameter> and
// table4.<controller> numbers, and no key is unknown. @throws ConfigError naming the key.
void CheckReportSection(const Json& report) {
  JsonReader r(report, "report");
  if (r.Has("$comment")) r.String("$comment");
  if (r.Has("controllers")) r.Raw("controllers");  // checked with the controllers to tune
  if (r.Has("seeds")) r.Number("seeds");           // checked with each profile
  JsonReader profiles = r.Object("profiles");
  for (const auto& [name, v] : report["profiles"].items()) {
    if (name == "$comment") {
      profiles.String(name);
      continue;
    }
    profiles.Object(name);
    ParseProfile(report, name);
  }
  profiles.Finish();
  if (r.Has("default_profile")) {
    const std::string d = r.String("default_profile");
    RequireThat(report["profiles"].contains(d) && d != "$comment", r.PathOf("default_profile"),
                "\"" + d + "\" is not a profile of report.profiles");
  }
  if (r.Has("paper")) {
    JsonReader paper = r.Object("paper");
    if (paper.Has("$comment")) paper.String("$comment");
    const auto controllers = [&](const std::string& table, bool per_parameter) {
      if (!paper.Has(table)) return;
      JsonReader t = paper.Object(table);
      for (const auto& [k, v] : report["paper"][table].items()) {
        if (k == "$comment") {
          t.String(k);
          continue;
        }
        ParseController(k, t.PathOf(k));
        if (!per_parameter) {
          t.Number(k);
          continue;
        }
        JsonReader c = t.Object(k);
        for (const auto& [key, x] : report["paper"][table][k].items()) c.Number(key);
        c.Finish();
      }
      t.Finish();
    };
    controllers("table3", true);
    controllers("table4", false);
    paper.Finish();
  }
  r.Finish();
}

std::string JoinCommand(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) s += (s.empty() ? "" : " ") + ShellQuote(a);
  return s;
}

struct Stage {
  std::string name;
  std::vector<std::string> args;  // after the program name
  /// A tuning seed may end without a verified feasible point (exit 3): its files are written
  /// and seeds.json ranks it below the verified seeds, so the pipeline goes on.
  bool infeasible_ok = false;
};

class Pipeline {
 public:
  /// `lock_fd`: the output directory's lock, which every stage inherits (so that a stage left
  /// running keeps the directory locked).
  /// `quiet`: no progress lines on stderr (the stages' own warnings still appear). `plot`
  /// false: every stage runs with --no-plot (in place of a --plot).
  Pipeline(std::string dir, size_t total, int lock_fd, bool quiet, bool plot)
      : dir_(std::move(dir)), total_(total), lock_fd_(lock_fd), quiet_(quiet), plot_(plot) {}

  /// Runs `adaptune <args>` with DIR as working directory, stdout to logs/<name>.log,
  /// stderr passed through. @throws std::runtime_error if it fails.
  void Run(Stage s) {
    if (!plot_) {
      bool said = false;
      for (auto& a : s.args)
        if (a == "--plot" || a == "--no-plot") {
          a = "--no-plot";
          said = true;
        }
      if (!said) s.args.push_back("--no-plot");
    }
    Begin(s.name, "adaptune " + JoinCommand(s.args));
    const std::string log = (fs::path(dir_) / "logs" / (s.name + ".log")).string();
    // Opened here, not in the child: the child changes directory first, and a relative --out
    // would put the log elsewhere (or nowhere).
    const int log_fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (log_fd < 0)
      throw std::runtime_error("cannot write the stage log " + log + ": " + std::strerror(errno));
    const auto t0 = std::chrono::steady_clock::now();
    // The argument vector is built before fork: the child of a threaded process may only make
    // async-signal-safe calls (no allocation) until execv.
    std::vector<std::string> all{"adaptune"};
    all.insert(all.end(), s.args.begin(), s.args.end());
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    // An interrupt of reproduce ends the running stage (which removes its own temporaries).
    std::optional<ScopedChild> child;
    pid_t pid = -1;
    {
      const SpawnGuard guard;
      pid = fork();
      if (pid == 0) {
        // Only async-signal-safe calls until execv. The stage dies with reproduce (also by
        // kill -9), holds the directory's lock, and gets the signal mask back.
        if (prctl(PR_SET_PDEATHSIG, SIGTERM) != 0 || getppid() != parent) _exit(127);
        if (lock_fd_ >= 0 && fcntl(lock_fd_, F_SETFD, 0) != 0) _exit(127);
        sigprocmask(SIG_SETMASK, &guard.child_mask(), nullptr);
        if (chdir(dir_.c_str()) != 0) _exit(127);
        if (dup2(log_fd, STDOUT_FILENO) < 0) _exit(127);
        execv("/proc/self/exe", argv.data());
        _exit(127);
      }
      if (pid > 0) child.emplace(pid);
    }
    close(log_fd);
    if (pid < 0) throw std::runtime_error("fork failed for stage " + s.name);
    int status = 0;
    const pid_t w = WaitChild(pid, &status);
    child.reset();  // reaped: its pid may be reused from now on
    const int rc = w != pid            ? 127
                   : WIFEXITED(status) ? WEXITSTATUS(status)
                                       : 128 + WTERMSIG(status);
    End(s.name, s.args, rc, Seconds(t0), "logs/" + s.name + ".log");
    if (rc != 0 && !(rc == kExitInfeasible && s.infeasible_ok))
      throw std::runtime_error("stage " + s.name + " failed with exit code " + std::to_string(rc) +
                               " (see " + log + ")");
  }

  /// An in-process stage (merging the tuned gains, writing the report).
  void RunInternal(const std::string& name, const std::string& description,
                   const std::function<void()>& body) {
    Begin(name, description);
    const auto t0 = std::chrono::steady_clock::now();
    body();
    End(name, {}, 0, Seconds(t0), "");
    stages_.back()["command"] = description;
  }

  Json ToJson(const std::string& profile, double total_s) const {
    Json j{{"profile", profile}, {"stages", stages_}};
    StampResult(&j, formats::kPipeline, total_s);
    return j;
  }

 private:
  double Seconds(std::chrono::steady_clock::time_point t0) const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  void Begin(const std::string& name, const std::string& what) {
    ++k_;
    if (quiet_) return;
    std::cerr << "[reproduce " << k_ << "/" << total_ << ", " << std::fixed << std::setprecision(1)
              << Seconds(start_) << " s] " << name << ": " << what << "\n";
    std::cerr.unsetf(std::ios::fixed);
  }
  void End(const std::string& name, const std::vector<std::string>& args, int rc, double wall,
           const std::string& log) {
    if (!quiet_ || rc != 0)
      std::cerr << "[reproduce " << k_ << "/" << total_ << ", " << std::fixed
                << std::setprecision(1) << Seconds(start_) << " s] " << name
                << (rc == 0 ? " done" : " FAILED") << " in " << std::setprecision(2) << wall
                << " s\n";
    std::cerr.unsetf(std::ios::fixed);
    std::vector<std::string> argv{"adaptune"};
    argv.insert(argv.end(), args.begin(), args.end());
    stages_.push_back({{"stage", k_},
                       {"name", name},
                       {"argv", argv},
                       {"command", "adaptune " + JoinCommand(args)},
                       {"cwd", "."},
                       {"exit_code", rc},
                       {"wall_time_s", wall},
                       {"stdout_log", log}});
  }

  std::string dir_;
  size_t total_;
  int lock_fd_;
  bool quiet_;
  bool plot_;
  size_t k_ = 0;
  Json stages_ = Json::array();
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// The --axis arguments of a map stage: the config's grid (read as `map` reads it) at the
// profile's point counts.
std::vector<std::string> GridAxes(const MapParams& map, const std::string& name,
                                  const std::vector<int>& points) {
  const std::string field = "map.grids." + name;
  const auto it = map.grids.find(name);
  RequireThat(it != map.grids.end(), field, "missing: the profile maps this grid");
  const std::vector<MapAxis>& grid = it->second;
  RequireThat(grid.size() == points.size(), field,
              "must be an array of " + std::to_string(points.size()) +
                  " axes (one per point count of the profile)");
  std::vector<std::string> args;
  for (size_t i = 0; i < points.size(); ++i) {
    const std::string label = field + "[" + std::to_string(i) + "]";
    RequireThat(grid[i].range, label,
                "must be a range {path, min, max, points}: the profile sets its point count");
    args.push_back("--axis");
    args.push_back(RangeAxis(grid[i].path, grid[i].min, grid[i].max, points[i], label).Spec());
  }
  return args;
}

std::string ArrayArg(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + FormatNumber(v[i]);
  return s + "]";
}

// A margin of result.json as a number for statistics: a number as it is, ">= x" as x (a lower
// bound), null (the level is not held even without delay) as 0.
double MarginValue(const Json& m) {
  if (m.is_number()) return m.get<double>();
  if (m.is_string()) {
    const std::string s = m.get<std::string>();
    return std::strtod(s.c_str() + (s.rfind(">= ", 0) == 0 ? 3 : 0), nullptr);
  }
  return 0.0;
}

// The two-sided Mann-Whitney U test of J(a) against J(b) over the seeds, with its verdict.
Json RankTest(const std::string& a, const std::string& b, const std::vector<double>& Ja,
              const std::vector<double>& Jb) {
  const MannWhitneyResult mw = MannWhitneyU(Ja, Jb);
  std::string verdict = "no significant difference at the 5 % level";
  if (mw.p_value < 0.05 && mw.direction != 0)
    verdict = (mw.direction < 0 ? a : b) + " better";  // lower J is better
  Json test = ToJson(mw);
  test["a"] = a;
  test["b"] = b;
  test["samples"] = "a = J(" + a + ") over the seeds, b = J(" + b + ") over the seeds";
  test["alpha"] = 0.05;
  test["verdict"] = verdict;
  return test;
}

// seeds.json: per tuned controller, every seed's J, margins, verification and bound flags, the
// median / min / max of each, and the seed whose gains the rest of the pipeline uses (lowest J
// among the verified, else lowest J); then the Mann-Whitney U test of every pair, and the
// paper's question, MRAC vs L1, as `rank_test` when both were tuned.
Json SeedStudy(const std::string& dir, const std::vector<std::string>& seeds,
               const std::vector<std::string>& tuned) {
  Json controllers = Json::object();
  std::map<std::string, std::vector<double>> J;
  for (const std::string& k : tuned) {
    Json runs = Json::array();
    std::map<std::string, std::vector<double>> values;
    std::string chosen;
    double chosen_J = 0;
    bool chosen_verified = false;
    int verified = 0;
    for (const auto& s : seeds) {
      const std::string rel = TuneDir(k, s) + "/result.json";
      const Json r = ReadJsonFile((fs::path(dir) / rel).string());
      const Json& b = r.at("best");
      const double j = tuner::ReadExactNumber(b.at("J"), rel + ": best.J");
      const bool passed = r.at("verification").at("passed").get<bool>();
      verified += passed;
      values["J"].push_back(j);
      values["time_delay_margin_s"].push_back(MarginValue(b.at("time_delay_margin_s")));
      for (const char* L : {"level_1", "level_2", "level_3"})
        values[std::string("hq_") + L].push_back(MarginValue(b.at("hq_delay_margin_s").at(L)));
      runs.push_back(Json{{"seed", std::stoull(s)},
                          {"file", rel},
                          {"J", b.at("J")},
                          {"feasible", b.at("feasible")},
                          {"verified", passed},
                          {"time_delay_margin_s", b.at("time_delay_margin_s")},
                          {"hq_delay_margin_s", b.at("hq_delay_margin_s")},
                          {"at_bound", b.at("at_bound")},
                          {"parameters", b.at("parameters")},
                          {"evaluations", r.at("evaluations")},
                          {"generations", r.at("generations")}});
      // Verified beats unverified; then lower J; ties keep the first seed.
      if (chosen.empty() || (passed && !chosen_verified) ||
          (passed == chosen_verified && j < chosen_J)) {
        chosen = s;
        chosen_J = j;
        chosen_verified = passed;
      }
    }
    Json stats = Json::object();
    for (const auto& [name, v] : values) stats[name] = ToJson(Summarise(v));
    J[k] = values["J"];
    controllers[k] = Json{{"runs", runs},
                          {"statistics", stats},
                          {"verified_seeds", verified},
                          {"chosen_seed", chosen},
                          {"chosen_verified", chosen_verified}};
  }
  Json pairs = Json::array();
  for (size_t i = 0; i < tuned.size(); ++i)
    for (size_t j = i + 1; j < tuned.size(); ++j)
      pairs.push_back(RankTest(tuned[i], tuned[j], J[tuned[i]], J[tuned[j]]));
  Json out{{"format", formats::kSeeds},
           {"version", kVersion},
           {"seeds", seeds},
           {"tuned", tuned},
           {"controllers", controllers},
           {"notes",
            "margins as numbers for the statistics: '>= x' counts as x, null (level not held "
            "without delay) as 0"},
           {"rank_tests", pairs}};
  if (J.count("mrac") && J.count("l1")) {
    Json t = RankTest("mrac", "l1", J["mrac"], J["l1"]);
    // The paper's names in the headline verdict.
    const std::string v = t["verdict"];
    t["verdict"] = v == "mrac better" ? "MRAC better" : v == "l1 better" ? "L1 better" : v;
    out["rank_test"] = t;
  }
  return out;
}

int RunReproduce(const ReproduceOptions& o) {
  const CaseConfig cfg = LoadCase(o.c);
  CheckReportSection(cfg.report);
  const std::string profile_name = o.profile.empty() ? DefaultProfile(cfg.report) : o.profile;
  const ReproduceProfile prof = ParseProfile(cfg.report, profile_name);
  Require(o.threads >= 0, "--threads", o.threads, "--threads >= 0");
  std::string seed = o.seed;
  if (seed.empty()) {
    RequireThat(cfg.tuner.contains("seed"), "tuner.seed",
                "missing: give a seed in the config or --seed");
    seed = cfg.tuner["seed"].dump();
  }
  RequireThat(seed.find_first_not_of("0123456789") == std::string::npos && !seed.empty(), "--seed",
              "must be a non-negative whole number, not '" + seed + "'");
  RequireThat(seed.size() <= 15, "--seed", "must be below 1e15, not '" + seed + "'");
  ParseDelayStrip(prof.strip, cfg.tdm.max_delay, "report.profiles." + profile_name + ".strip");
  const MapParams map = ReadMapParams(cfg);
  const auto malpha_axes = GridAxes(map, "malpha_mq", prof.malpha_mq_points);
  const auto lambda_axes = GridAxes(map, "lambda", {prof.lambda_points});
  // The controllers to tune and compare: report.controllers, else every tunable one.
  std::vector<std::string> tuned_names;
  if (cfg.report.contains("controllers")) {
    const Json& c = cfg.report["controllers"];
    RequireThat(c.is_array() && !c.empty(), "report.controllers",
                "expected a non-empty array of controller names");
    const auto tunable = TunableControllers();
    for (size_t i = 0; i < c.size(); ++i) {
      const std::string field = "report.controllers[" + std::to_string(i) + "]";
      RequireThat(c[i].is_string(), field, "expected a string");
      const ControllerKind k = ParseController(c[i].get<std::string>(), field);
      RequireThat(std::find(tunable.begin(), tunable.end(), k) != tunable.end(), field,
                  c[i].get<std::string>() + " has no tunable gains");
      RequireThat(std::find(tuned_names.begin(), tuned_names.end(), Name(k)) == tuned_names.end(),
                  field, "given twice");
      tuned_names.push_back(Name(k));
    }
  } else {
    for (ControllerKind k : TunableControllers()) tuned_names.push_back(Name(k));
  }
  const bool paper_pair =
      std::find(tuned_names.begin(), tuned_names.end(), "mrac") != tuned_names.end() &&
      std::find(tuned_names.begin(), tuned_names.end(), "l1") != tuned_names.end();
  RequireThat(paper_pair, "report.controllers",
              "must include mrac and l1: the report compares the paper's two controllers");
  // Every stage's settings, checked before the first stage runs: the tuner section as the
  // tune stages will read it (with the profile's budget), the desired response it tracks, the
  // frf section with the profile's windows (map and strip are checked above).
  {
    Json tuner = cfg.tuner;
    tuner["population"] = prof.population;
    tuner["max_generations"] = prof.max_generations;
    tuner["max_stall_generations"] = prof.max_stall_generations;
    try {
      tuner::ReadTunerOptions(tuner);
    } catch (const ConfigError& e) {
      throw ConfigError(e.path(), std::string(e.what()) + " (with profile " + profile_name + ")");
    }
    RequireDesired(cfg, cfg.command.Sample(cfg.sim.dt, StepsFor(cfg.sim.horizon, cfg.sim.dt)));
    CaseConfig frf_cfg = cfg;
    if (!prof.frf_windows_s.empty()) frf_cfg.frf["windows_s"] = prof.frf_windows_s;
    ReadFrf(frf_cfg);
    CheckPulseRun(cfg, ReadHqParams(cfg), map);
    if (cfg.resolved.contains("pareto")) {
      // The pareto stage's section, with the profile's budget in place of the section's.
      CaseConfig pareto_cfg = cfg;
      if (prof.pareto_population > 0) pareto_cfg.pareto["population"] = prof.pareto_population;
      if (prof.pareto_max_generations >= 0)
        pareto_cfg.pareto["max_generations"] = prof.pareto_max_generations;
      try {
        tuner::ReadParetoOptions(pareto_cfg);
      } catch (const ConfigError& e) {
        throw ConfigError(e.path(), std::string(e.what()) + " (with profile " + profile_name + ")");
      }
    }
    if (!cfg.montecarlo.empty()) {
      const MonteCarloParams mc = ReadMonteCarloParams(cfg);
      const tuner::WorstCaseOptions wo = tuner::ReadWorstCaseOptions(mc);
      tuner::BoxGrid(
          mc, prof.worstcase_grid_points > 0 ? prof.worstcase_grid_points : wo.grid_points,
          wo.max_grid_cells, "report.profiles." + profile_name + ".worstcase_grid_points");
    }
  }
  // Built in DIR.incomplete and swapped into DIR once complete (an earlier reproduce output at
  // DIR is replaced then): an interrupted or failed run leaves DIR.incomplete, never a DIR that
  // looks finished. Only directories reproduce made itself (its marker, or an earlier
  // version's pipeline.json) are ever cleared or replaced; symbolic links are refused.
  std::string final_dir = fs::path(o.out).lexically_normal().string();
  while (final_dir.size() > 1 && final_dir.back() == '/') final_dir.pop_back();
  {
    const std::string leaf = fs::path(final_dir).filename().string();
    RequireThat(!final_dir.empty() && final_dir != "/" && leaf != "." && leaf != "..", "--out",
                "\"" + o.out + "\" cannot be replaced by a new directory: give one to create");
    const fs::path abs = fs::absolute(final_dir).lexically_normal();
    const fs::path cwd = fs::current_path();
    RequireThat(
        std::mismatch(abs.begin(), abs.end(), cwd.begin(), cwd.end()).first != abs.end(), "--out",
        "\"" + o.out + "\" is the working directory or contains it: give a directory to create");
  }
  const std::string incomplete = final_dir + ".incomplete";
  const auto made_by_reproduce = [](const std::string& d) {
    std::error_code ec;
    if (fs::exists(fs::path(d) / kReproduceMarker, ec) ||
        fs::exists(fs::path(d) / "pipeline.json", ec))
      return true;
    for (const auto& e : fs::directory_iterator(d, ec))
      if (e.path().filename() != kLockFile) return false;
    return true;  // empty
  };
  for (const std::string& d : {final_dir, incomplete}) {
    std::error_code ec;
    RequireThat(!fs::is_symlink(fs::symlink_status(d, ec)), "--out",
                "\"" + d + "\" is a symbolic link: reproduce writes a directory of its own");
    if (!fs::exists(d, ec)) continue;
    RequireThat(fs::is_directory(d, ec), "--out", "\"" + d + "\" exists and is not a directory");
    RequireThat(made_by_reproduce(d), "--out",
                "\"" + d +
                    "\" exists and is not an adaptune reproduce directory: reproduce only replaces "
                    "its own output; choose another --out");
  }
  // DIR itself is locked for the whole run when it exists (report --in takes the same lock).
  std::optional<OutputDir> final_lock;
  if (fs::exists(final_dir)) {
    final_lock.emplace(final_dir);
    final_lock->Create();
  }
  OutputDir out(incomplete);
  out.Create();  // takes its lock: a second reproduce into the same --out is refused
  // What an interrupted earlier run left there goes (its lock was free, so it has ended).
  for (const auto& e : fs::directory_iterator(out.dir()))
    if (e.path().filename() != kLockFile) fs::remove_all(e.path());
  out.WriteText(kReproduceMarker, "made by adaptune reproduce; renamed to " +
                                      fs::path(final_dir).filename().string() + " when complete\n");
  fs::create_directories(fs::path(out.dir()) / "logs");
  out.WriteJson("config.json", cfg.resolved);
  const std::string threads = std::to_string(o.threads);
  const std::string tuned = "tuned_config.json";
  const auto tune = [&](const std::string& k, const std::string& s) {
    const std::string dir = TuneDir(k, s);
    return Stage{
        dir,
        {"tune", "--config", "config.json", "--controller", k, "--seed", s, "--population",
         std::to_string(prof.population), "--max-generations", std::to_string(prof.max_generations),
         "--max-stall-generations", std::to_string(prof.max_stall_generations), "--threads",
         threads, "--quiet", "--plot", "--out", dir},
        true};
  };
  const auto tdm = [&](const std::string& k, bool strip) {
    std::vector<std::string> a{"tdm", "--config", tuned, "--controller", k, "--out", "tdm_" + k};
    if (strip) a.insert(a.end() - 2, {"--strip", prof.strip});
    return Stage{"tdm_" + k, a};
  };
  const auto sim = [&](const std::string& k) {
    return Stage{"sim_" + k,
                 {"simulate", "--config", tuned, "--controller", k, "--out", "sim_" + k}};
  };
  std::vector<std::string> map_m{"map", "--config", tuned};
  map_m.insert(map_m.end(), malpha_axes.begin(), malpha_axes.end());
  map_m.insert(map_m.end(), {"--threads", threads, "--quiet", "--out", "map_malpha_mq"});
  std::vector<std::string> map_l{"map", "--config", tuned};
  map_l.insert(map_l.end(), lambda_axes.begin(), lambda_axes.end());
  map_l.insert(map_l.end(), {"--threads", threads, "--quiet", "--out", "map_lambda"});
  std::vector<std::string> frf{"frf", "--config", tuned, "--threads", threads, "--out", "frf"};
  // The handling-qualities criteria of the baseline and every tuned controller, nominal and at
  // their HQ delay margins.
  std::string hq_controllers = "baseline";
  for (const auto& k : tuned_names) hq_controllers += "," + k;
  const std::vector<std::string> hq{
      "hq",    "--config", tuned, "--controllers", hq_controllers, "--at-hq-margins", "--threads",
      threads, "--out",    "hq"};
  if (!prof.frf_windows_s.empty())
    frf.insert(frf.begin() + 3, {"--set", "frf.windows_s=" + ArrayArg(prof.frf_windows_s)});

  // The filter's share of L1's difference: MRAC run with L1's tuned adaptation gains.
  Stage mrac_at_l1{"cost_mrac_at_l1_gains",
                   {"cost", "--config", "mrac_at_l1_gains.json", "--controller", "mrac", "--out",
                    "cost_mrac_at_l1_gains"}};
  std::vector<Stage> after_merge{tdm("baseline", false)};
  for (const auto& k : tuned_names) after_merge.push_back(tdm(k, true));
  if (paper_pair) after_merge.push_back(mrac_at_l1);
  after_merge.push_back(
      {"margins",
       {"margins", "--config", tuned, "--controller", "baseline", "--plot", "--out", "margins"}});
  after_merge.push_back(sim("baseline"));
  for (const auto& k : tuned_names) after_merge.push_back(sim(k));
  after_merge.insert(
      after_merge.end(),
      {{"map_malpha_mq", map_m},
       {"map_lambda", map_l},
       {"frf", frf},
       {"hq", hq},
       {"l1cond", {"l1cond", "--config", tuned, "--out", "l1cond"}},
       // The checks set their own adaptation gains; they run on the case as given (its l1.k), as
       // the core tests do: with a tuned k at its upper bound, k dt = 0.3 and the sampled
       // bandwidth check is no longer accurate to 0.2 %.
       {"equivalence", {"equivalence", "--config", "config.json", "--out", "equivalence"}}});
  // Dispersed robustness and the worst case of the baseline and every tuned controller, when the
  // config has a montecarlo section: the same samples in both (seed montecarlo.seed).
  if (!cfg.montecarlo.empty()) {
    const std::string samples = prof.montecarlo_samples > 0
                                    ? std::to_string(prof.montecarlo_samples)
                                    : std::to_string(ReadMonteCarloParams(cfg).samples);
    after_merge.push_back(
        {"montecarlo",
         {"montecarlo", "--config", tuned, "--controllers", hq_controllers, "--samples", samples,
          "--threads", threads, "--quiet", "--out", "montecarlo"}});
    std::vector<std::string> wc_controllers{"baseline"};
    wc_controllers.insert(wc_controllers.end(), tuned_names.begin(), tuned_names.end());
    for (const auto& k : wc_controllers) {
      std::vector<std::string> a{"worstcase", "--config",  tuned,   "--controller",
                                 k,           "--samples", samples, "--threads",
                                 threads,     "--quiet",   "--out", "worstcase_" + k};
      if (prof.worstcase_grid_points > 0)
        a.insert(a.end() - 2, {"--grid-points", std::to_string(prof.worstcase_grid_points)});
      after_merge.push_back({"worstcase_" + k, a});
    }
  }
  std::vector<std::string> seeds;
  for (int i = 0; i < prof.seeds; ++i) seeds.push_back(std::to_string(std::stoull(seed) + i));
  // Without gnuplot: the same as --no-plot, after a warning.
  const bool plot = WillPlot(o.f.plot, "reproduce");
  const auto t0 = std::chrono::steady_clock::now();
  const bool run_pareto = cfg.resolved.contains("pareto");
  Pipeline p(out.dir(),
             tuned_names.size() * seeds.size() + 1 + after_merge.size() + (run_pareto ? 1 : 0) + 1,
             out.lock_fd(), o.f.quiet, plot);
  std::cerr << "adaptune reproduce: profile " << profile_name << ", seeds " << seeds.front() << ".."
            << seeds.back() << " (" << seeds.size() << " per controller), population "
            << prof.population << " x " << prof.max_generations << " generations, into "
            << out.dir() << "\n";
  for (const auto& k : tuned_names)
    for (const auto& s : seeds) p.Run(tune(k, s));
  p.RunInternal(
      "merge",
      "seeds.json: every seed's tuned result, their statistics and the rank tests; "
      "tuned_config.json = config.json with each tuned controller's section from its "
      "best verified seed; mrac_at_l1_gains.json = tuned_config.json with MRAC's "
      "adaptation gains set to L1's",
      [&] {
        const auto m0 = std::chrono::steady_clock::now();
        Json summary = SeedStudy(out.dir(), seeds, tuned_names);
        summary["provenance"] = Provenance(cfg);
        summary["timing"] = {
            {"wall_time_s",
             std::chrono::duration<double>(std::chrono::steady_clock::now() - m0).count()}};
        out.WriteJson("seeds.json", summary);
        Json merged = cfg.resolved;
        for (const auto& k : tuned_names) {
          const std::string section = Info(ParseController(k)).section;
          const std::string dir = TuneDir(k, summary["controllers"][k]["chosen_seed"]);
          merged[section] = ReadJsonFile(out.Path(dir + "/tuned.json")).at(section);
        }
        ParseConfig(merged);  // the merged case must be a valid one
        out.WriteJson(tuned, merged);
        if (paper_pair) {
          Json at_l1 = merged;
          for (const char* key : {"gamma", "gamma_lambda"}) at_l1["mrac"][key] = merged["l1"][key];
          ParseConfig(at_l1);
          out.WriteJson("mrac_at_l1_gains.json", at_l1);
        }
      });
  for (const auto& s : after_merge) p.Run(s);
  if (run_pareto) {
    // The trade-off fronts of every tuned controller, tune's chosen seed marked on them.
    std::vector<std::string> a{"pareto", "--config", "config.json", "--controllers"};
    std::string list;
    for (const auto& k : tuned_names) list += (list.empty() ? "" : ",") + k;
    a.push_back(list);
    const Json chosen = ReadJsonFile(out.Path("seeds.json"));
    for (const auto& k : tuned_names)
      a.insert(a.end(), {"--tuned", k + "=" + TuneDir(k, chosen["controllers"][k]["chosen_seed"]) +
                                        "/result.json"});
    if (prof.pareto_population > 0)
      a.insert(a.end(), {"--population", std::to_string(prof.pareto_population)});
    if (prof.pareto_max_generations >= 0)
      a.insert(a.end(), {"--max-generations", std::to_string(prof.pareto_max_generations)});
    a.insert(a.end(), {"--threads", threads, "--quiet", "--out", "pareto"});
    p.Run(Stage{"pareto", a});
  }
  const auto write_pipeline = [&] {
    Json j = p.ToJson(profile_name,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    j["seed"] = seed;
    j["seeds"] = seeds;
    j["tuned"] = tuned_names;
    j["threads"] = o.threads;
    j["figures"] = plot;  // false: drawn by no stage, and the report says so
    j["profile_settings"] = cfg.report["profiles"][profile_name];
    j["provenance"] = Provenance(cfg);
    out.WriteJson("pipeline.json", j);
  };
  write_pipeline();
  p.RunInternal("report", "report.html and report.md from the results (adaptune report --in .)",
                [&] { WriteReport(out.dir()); });
  write_pipeline();
  // The report's wall-time table reads pipeline.json: rebuild it once the report stage's own
  // time is recorded, so that `report --in` gives the same page; the figures stay as drawn.
  WriteReport(out.dir(), /*draw_figures=*/false);
  // Complete: into place. An earlier output is swapped out in one step (renameat2 with
  // RENAME_EXCHANGE), then removed from its new name DIR.incomplete.
  if (fs::exists(final_dir)) {
    if (renameat2(AT_FDCWD, out.dir().c_str(), AT_FDCWD, final_dir.c_str(), RENAME_EXCHANGE) != 0)
      throw std::runtime_error("cannot swap " + out.dir() + " into " + final_dir + ": " +
                               std::strerror(errno));
    fs::remove_all(out.dir());
  } else {
    fs::rename(out.dir(), final_dir);
  }
  const std::string html = (fs::path(final_dir) / "report.html").string();
  const std::string md = (fs::path(final_dir) / "report.md").string();
  std::cout << "reproduce: profile " << profile_name << " done in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s; wrote " << html << " and " << md << "\n";
  return 0;
}

}  // namespace

void RegisterReproduce(CLI::App& app, int* exit_code) {
  auto o = std::make_shared<ReproduceOptions>();
  CLI::App* sub =
      app.add_subcommand("reproduce",
                         "tune every tunable controller over several seeds, evaluate them "
                         "(margins, histories, maps, frequency responses, HQ criteria, L1 "
                         "condition, equivalence, Monte Carlo, worst cases, fronts) and write "
                         "the report");
  AddCaseOptions(sub, &o->c);
  sub->add_option("--out", o->out, "output directory (one subdirectory per stage)")
      ->type_name("DIR")
      ->required();
  sub->add_option("--profile", o->profile,
                  "a profile of report.profiles: quick or full (default report.default_profile)")
      ->check(NonEmpty());
  sub->add_option("--seed", o->seed,
                  "first GA seed of every controller's tunings (default tuner.seed); the profile's "
                  "seeds are this, this + 1, ...")
      ->check(NonEmpty());
  sub->add_option("--threads", o->threads, "worker threads of every stage (0: all cores)")
      ->check(IntegerIn(0, 4096))
      ->capture_default_str();
  AddCommonFlags(sub, &o->f, true,
                 "every stage's figures and the report's (--no-plot: a report without figures)",
                 "progress lines");
  sub->callback([o, exit_code] { *exit_code = Guarded([o] { return RunReproduce(*o); }); });
}

}  // namespace adaptune::cli
