// A corrupted tuning checkpoint is refused (exit 2 naming the file and the field), never
// trusted and never a crash: a table of targeted edits through `adaptune tune --resume`, a
// deterministic mutation test of the reader the CLI uses (tuner::ReadCheckpoint), and a real
// `tune` killed with SIGKILL mid-run and resumed to the uninterrupted result.
#include "adaptune/tuner/checkpoint.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <thread>
#include <typeinfo>

#include "adaptune/tuner/rng.h"
#include "adaptune/tuner/tune.h"
#include "adaptune/version.h"
#include "tests/test_util.h"

namespace adaptune::tuner {
namespace {

namespace fs = std::filesystem;
using testing::PaperConfigPath;
using testing::ReadText;

// The tiny base run: L1 (5 genes), population 6, one generation after the initial population.
constexpr const char* kTiny = "--controller l1 --population 6 --seed 9 --quiet --threads 1";

void WriteText(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

struct CliRun {
  int code;
  std::string err;
};

CliRun Tune(const std::string& args, const fs::path& err_file) {
  const int rc = testing::RunShell("tune " + args + " > /dev/null 2> " + err_file.string());
  return {rc, ReadText(err_file.string())};
}

// Every file of a directory with its content.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(dir))
    m[e.path().filename().string()] = ReadText(e.path().string());
  return m;
}

Json WithoutTiming(const std::string& text) {
  Json j = Json::parse(text);
  j.erase("timing");
  j.erase("checksum");
  return j;
}

// The base of the tests: a tiny run's checkpoint at generation 1 of max_generations 1.
class Checkpoint : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() /
                         ("adaptune_checkpoint_test_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    fs::create_directories(*root_);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete base_text_;
    base_text_ = nullptr;
  }
  static const fs::path& root() { return *root_; }

  // The directory of `adaptune tune` (made on first use, once per process).
  static fs::path base_dir() {
    const fs::path dir = root() / "base";
    if (base_text_) return dir;
    const CliRun r = Tune("--config " + PaperConfigPath() + " " + kTiny +
                              " --max-generations 1 --out " + dir.string(),
                          root() / "base_stderr.txt");
    if (r.code != 0) throw std::runtime_error("the base run failed: " + r.err);
    // Its wall-clock time fixed (and resealed), so that the tests see the same text on every
    // run.
    Json cp = Json::parse(ReadText((dir / "checkpoint.json").string()));
    EXPECT_EQ(cp["checksum"], CheckpointChecksum(cp));
    cp["timing"]["elapsed_s"] = 2.5;
    base_text_ = new std::string(SealCheckpoint(cp).dump(2));
    WriteText(dir / "checkpoint.json", *base_text_);
    return dir;
  }
  static const std::string& base_text() {
    base_dir();
    return *base_text_;
  }
  static Json base() { return Json::parse(base_text()); }

  // The same checkpoint made in-process as the CLI makes it (Tuning::Run, Checkpoint, timing,
  // SealCheckpoint) but without the CLI's summary: the mutation test's start, seconds faster.
  static std::string InProcessText() {
    const CaseConfig cfg =
        testing::PaperCase({"tuner.population=6", "tuner.seed=9", "tuner.max_generations=1"});
    const Tuning t(cfg, ControllerKind::kL1, 1);
    const TuneOutcome out = t.Run();  // the final state: what the CLI writes last
    Json cp = t.Checkpoint(*out.ga);
    cp["timing"] = {{"elapsed_s", 2.5}};
    return SealCheckpoint(cp).dump(2);
  }

 private:
  static fs::path* root_;
  static std::string* base_text_;
};
fs::path* Checkpoint::root_ = nullptr;
std::string* Checkpoint::base_text_ = nullptr;

TEST_F(Checkpoint, WrittenWithAValidChecksumAndReadBack) {
  const Json cp = base();
  EXPECT_EQ(cp["format"], kCheckpointFormat);
  EXPECT_EQ(cp["checksum"], CheckpointChecksum(cp));
  EXPECT_EQ(cp["state"]["seed"], 9);
  // Which program wrote it: adaptune --version's.
  EXPECT_EQ(cp["version"], kVersion);
  EXPECT_EQ(cp["git_commit"], kGitCommit);
  const ResumePoint r = ReadCheckpoint(base_text(), "checkpoint.json");
  EXPECT_EQ(r.writer.version, kVersion);
  EXPECT_EQ(r.writer.git_commit, kGitCommit);
  EXPECT_EQ(r.writer.OtherCommitWarning(), "");
  EXPECT_EQ(r.kind, ControllerKind::kL1);
  EXPECT_EQ(r.state.generation, 1);
  EXPECT_EQ(StateToJson(r.state), cp["state"]);
  // Reformatting keeps the values and so the checksum.
  EXPECT_NO_THROW(ReadCheckpoint(cp.dump(), "checkpoint.json"));
  EXPECT_NO_THROW(ReadCheckpoint(cp.dump(7), "checkpoint.json"));
  // The mutation test's in-process checkpoint is this one.
  EXPECT_EQ(InProcessText(), base_text());
}

// --- the table of corrupted checkpoints, through `tune --resume` -------------------------

struct Corruption {
  const char* name;
  // Edits the parsed checkpoint (then resealed unless `raw`), or, if `text` is set, replaces
  // the file's text.
  std::function<void(Json&)> edit;
  std::function<std::string(const std::string&)> text;
  bool reseal;
  const char* expect;  // in the message, after the file's path
};

Json& Pop(Json& cp, int i) { return cp["state"]["population"][i]; }

// The best and the worst individual of the base population.
int Ranked(const Json& cp, bool best) {
  const GaState s = StateFromJson(cp["state"], "state");
  const std::vector<int> order = RankOrder(s.population);
  return best ? order.front() : order.back();
}

std::vector<Corruption> Corruptions() {
  auto edit = [](const char* name, std::function<void(Json&)> f, const char* expect) {
    return Corruption{name, std::move(f), nullptr, true, expect};
  };
  return {
      edit(
          "fake J", [](Json& cp) { Pop(cp, Ranked(cp, true))["f"]["J"] = 1e-6; },
          "state.log[1].best is not the best individual of state.population"),
      edit(
          "fake J in the log", [](Json& cp) { cp["state"]["log"][1]["best"]["f"]["J"] = 1e-6; },
          "state.log[1].best is not the best individual of state.population"),
      edit(
          "NaN gene", [](Json& cp) { Pop(cp, 2)["x"][1] = "nan"; },
          "state.population[2].x[1]: expected a finite number, got \"nan\""),
      edit(
          "NaN J", [](Json& cp) { Pop(cp, 2)["f"]["J"] = "nan"; },
          "state.population[2].f.J = nan: J is a finite number or \"inf\""),
      edit(
          "out-of-bounds gene", [](Json& cp) { Pop(cp, 3)["x"][4] = 3.0; },
          "state.population[3].x[4] = 3 lies outside the bounds [0, 2.477"),
      edit(
          "changed seed (config)", [](Json& cp) { cp["config"]["tuner"]["seed"] = 10; },
          "state.seed = 9 differs from config.tuner.seed = 10"),
      edit(
          "changed seed (state)", [](Json& cp) { cp["state"]["seed"] = 10; },
          "state.seed = 10 differs from config.tuner.seed = 9"),
      edit(
          "seed above 2^53", [](Json& cp) { cp["state"]["seed"] = 9007199254740993ull; },
          "state.seed = 9007199254740993 violates 0 <= state.seed <= 9007199254740992"),
      edit(
          "negative stall", [](Json& cp) { cp["state"]["stall"] = -1; },
          "state.stall = -1 violates 0 <= state.stall <= 1000000000"),
      edit(
          "negative evaluations", [](Json& cp) { cp["state"]["evaluations"] = -11; },
          "state.evaluations = -11 violates 0 <="),
      edit(
          "evaluations off by one", [](Json& cp) { cp["state"]["evaluations"] = 12; },
          "state.evaluations = 12 violates state.evaluations = population + generation * "
          "children (= 11)"),
      edit(
          "gene vector one short", [](Json& cp) { Pop(cp, 3)["x"].erase(4); },
          "state.population[3].x has 4 values, the problem has 5 genes"),
      edit(
          "gene vector one long", [](Json& cp) { Pop(cp, 3)["x"].push_back(0.5); },
          "state.population[3].x has 6 values, the problem has 5 genes"),
      edit(
          "log best gene vector one short",
          [](Json& cp) { cp["state"]["log"][0]["best"]["x"].erase(0); },
          "state.log[0].best.x has 4 values, the problem has 5 genes"),
      edit(
          "generation = 1e12", [](Json& cp) { cp["state"]["generation"] = 1000000000000ll; },
          "state.generation = 1000000000000 violates 0 <= state.generation <= 1000000000"),
      edit(
          "generation = 1e12 as a float", [](Json& cp) { cp["state"]["generation"] = 1e12; },
          "state.generation: expected a non-negative integer, got 1000000000000.0"),
      edit(
          "generation = INT_MAX + 1", [](Json& cp) { cp["state"]["generation"] = 2147483648ll; },
          "state.generation = 2147483648 violates"),
      edit(
          "generation beyond max_generations", [](Json& cp) { cp["state"]["generation"] = 2; },
          "state.generation = 2 violates state.generation <= config.tuner.max_generations (= 1)"),
      edit(
          "stall beyond its generation",
          [](Json& cp) {
            cp["state"]["stall"] = 3;
            cp["state"]["log"][1]["stall"] = 3;
          },
          "state.stall = 3 exceeds its generation 1"),
      edit(
          "log entry missing", [](Json& cp) { cp["state"]["log"].erase(1); },
          "state.log has 1 entries, generations 0..1 need 2"),
      edit(
          "individual missing", [](Json& cp) { cp["state"]["population"].erase(5); },
          "state.population has 5 individuals, config.tuner.population is 6"),
      edit(
          "extras one short", [](Json& cp) { Pop(cp, 1)["f"]["extras"].erase(0); },
          "state.population[1].f.extras has 5 values, the problem has 6"),
      edit(
          "negative violation", [](Json& cp) { Pop(cp, 1)["f"]["violation"] = -0.5; },
          "state.population[1].f.violation = -0.5: violation is >= 0 or \"inf\""),
      edit(
          "wrong type: generation a string", [](Json& cp) { cp["state"]["generation"] = "1"; },
          "state.generation: expected a non-negative integer, got \"1\""),
      edit(
          "wrong type: fitness an array", [](Json& cp) { Pop(cp, 0)["f"] = Json::array(); },
          "state.population[0].f: expected an object"),
      edit(
          "wrong type: population an object",
          [](Json& cp) { cp["state"]["population"] = Json::object(); },
          "state.population: expected a non-empty array"),
      edit(
          "wrong type: state a number", [](Json& cp) { cp["state"] = 1; },
          "state: expected an object"),
      edit(
          "wrong type: config a string", [](Json& cp) { cp["config"] = "paper"; },
          "config: expected an object"),
      edit(
          "missing key", [](Json& cp) { cp["state"].erase("stall_reference"); },
          "state.stall_reference: missing"),
      edit(
          "unknown key", [](Json& cp) { cp["state"]["extra"] = 1; }, "state.extra: unknown key"),
      edit(
          "damaged RNG state", [](Json& cp) { cp["state"]["rng_mt19937_64"] = "1 2 3"; },
          "state.rng_mt19937_64 is not an mt19937_64 state"),
      edit(
          "RNG state with trailing text",
          [](Json& cp) {
            cp["state"]["rng_mt19937_64"] = cp["state"]["rng_mt19937_64"].get<std::string>() + " 7";
          },
          "state.rng_mt19937_64 is not an mt19937_64 state in the standard's text form"),
      edit(
          "stall reference changed", [](Json& cp) { cp["state"]["stall_reference"]["J"] = 0.5; },
          "state.stall_reference is not the best of generation 1"),
      edit(
          "feasible fraction changed",
          [](Json& cp) { cp["state"]["log"][1]["feasible_fraction"] = 0.25; },
          "state.log[1].feasible_fraction = 0.25 is not a fraction k / 6"),
      edit(
          "feasible fraction of the population changed",
          [](Json& cp) {
            const double f = cp["state"]["log"][1]["feasible_fraction"].get<double>();
            cp["state"]["log"][1]["feasible_fraction"] = f > 0.5 ? f - 1.0 / 6 : f + 1.0 / 6;
          },
          "individuals of state.population are feasible"),
      edit(
          "negative elapsed time", [](Json& cp) { cp["timing"]["elapsed_s"] = -1.0; },
          "timing.elapsed_s: expected a finite number >= 0, got -1.0"),
      edit(
          "algorithm changed", [](Json& cp) { cp["algorithm"] = "ga+cobyla"; },
          "algorithm: \"ga+cobyla\" differs from config.tuner.algorithm = \"ga\""),
      edit(
          "controller changed", [](Json& cp) { cp["controller"] = "mrac"; },
          "state.population[0].x has 5 values, the problem has 4 genes"),
      edit(
          "controller not tunable", [](Json& cp) { cp["controller"] = "baseline"; },
          "controller: \"baseline\" is not a tunable controller"),
      edit(
          "config invalid", [](Json& cp) { cp["config"]["tuner"]["population"] = 3; },
          "config: tuner.population = 3 violates tuner.population >= 4"),
      edit(
          "format 1 (no checksum)",
          [](Json& cp) {
            cp["format"] = "adaptune-tune-checkpoint-1";
            cp.erase("checksum");
          },
          "format: adaptune-tune-checkpoint-1 was written by an older adaptune and has no "
          "checksum"),
      edit(
          "format 2 (no version)",
          [](Json& cp) {
            cp["format"] = "adaptune-tune-checkpoint-2";
            cp.erase("version");
            cp.erase("git_commit");
          },
          "format: adaptune-tune-checkpoint-2 was written by an older adaptune and does not say "
          "which version it was"),
      // Same seed, same result holds for one program: another version's checkpoint is refused.
      edit(
          "another version", [](Json& cp) { cp["version"] = "0.0.9"; },
          "version: written by adaptune 0.0.9 (commit "),
      edit(
          "version missing", [](Json& cp) { cp.erase("version"); }, "version: missing"),
      edit(
          "git_commit not a string", [](Json& cp) { cp["git_commit"] = 7; },
          "git_commit: missing or not a string"),
      Corruption{"checksum mismatch (a gene changed, not resealed)",
                 [](Json& cp) { Pop(cp, 2)["x"][0] = Pop(cp, 2)["x"][0].get<double>() + 1e-9; },
                 nullptr, false, "checksum: stored fnv1a64:"},
      Corruption{"checksum mismatch (fake J, not resealed)",
                 [](Json& cp) { Pop(cp, Ranked(cp, false))["f"]["J"] = 1e-6; }, nullptr, false,
                 "the checkpoint was modified or damaged after it was written; not resumed"},
      Corruption{"checksum missing", [](Json& cp) { cp.erase("checksum"); }, nullptr, false,
                 "checksum: missing or not a string"},
      Corruption{"truncated file", nullptr,
                 [](const std::string& t) { return t.substr(0, t.size() / 2); }, false,
                 "checkpoint: malformed JSON"},
      Corruption{"empty file", nullptr, [](const std::string&) { return std::string(); }, false,
                 "(the file is truncated or damaged)"},
      Corruption{"not JSON", nullptr,
                 [](const std::string&) { return std::string("generation: 3\n"); }, false,
                 "checkpoint: malformed JSON"},
      Corruption{"a million nested arrays", nullptr,
                 // Without the depth check the checksum's serialiser overflowed the stack on this.
                 [](const std::string&) {
                   return "{\"format\": \"adaptune-tune-checkpoint-3\", \"checksum\": \"\", "
                          "\"state\": " +
                          std::string(1000000, '[') + std::string(1000000, ']') + "}";
                 },
                 false, "checkpoint: nests arrays and objects deeper than 64 levels"},
      Corruption{"duplicate key", nullptr,
                 [](const std::string& t) {
                   std::string d = t;
                   const size_t at = d.find("\"generation\": 1,");
                   d.insert(at, "\"generation\": 0, ");
                   return d;
                 },
                 false, "checkpoint: duplicate key state.generation"},
      Corruption{"JSON but not an object", nullptr,
                 [](const std::string&) { return std::string("[1, 2, 3]"); }, false,
                 "checkpoint: expected a JSON object, got array"},
  };
}

TEST_F(Checkpoint, EveryCorruptionIsRefusedWithExitTwoNamingTheFieldAndNothingWritten) {
  int n = 0;
  for (const Corruption& c : Corruptions()) {
    SCOPED_TRACE(c.name);
    const fs::path dir = root() / ("case" + std::to_string(n++));
    fs::remove_all(dir);
    fs::copy(base_dir(), dir);
    const fs::path file = dir / "checkpoint.json";
    std::string text;
    if (c.text) {
      text = c.text(base_text());
    } else {
      Json cp = base();
      c.edit(cp);
      text = (c.reseal ? SealCheckpoint(cp) : cp).dump(2);
    }
    WriteText(file, text);
    const auto before = Snapshot(dir);
    const CliRun r = Tune("--resume " + dir.string(), root() / "stderr.txt");
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(file.string() + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    EXPECT_EQ(Snapshot(dir), before) << "the directory was written to";
    // In-process, the same refusal as a ConfigError.
    try {
      ReadCheckpoint(text, file.string());
      ADD_FAILURE() << "accepted in-process";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
    }
    std::cout << "  " << c.name << " -> exit " << r.code << ": " << r.err;
  }
  EXPECT_GE(n, 40);
}

TEST_F(Checkpoint, AnEndlessFileIsRefusedNotReadForever) {
  const fs::path dir = root() / "endless";
  fs::remove_all(dir);
  fs::copy(base_dir(), dir);
  fs::remove(dir / "checkpoint.json");
  fs::create_symlink("/dev/zero", dir / "checkpoint.json");
  const CliRun r = Tune("--resume " + dir.string(), root() / "stderr.txt");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("is larger than 64 MiB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "checkpoint.json.tmp"));
}

// A checkpoint of this version from another commit (a development build) resumes; the
// warning says so once, and the result records which program wrote the checkpoint.
TEST_F(Checkpoint, AResumedRunRecordsTheCheckpointsWriter) {
  const fs::path dir = root() / "writer";
  fs::remove_all(dir);
  fs::copy(base_dir(), dir);
  Json cp = base();
  cp["git_commit"] = "0123456789ab";
  WriteText(dir / "checkpoint.json", SealCheckpoint(cp).dump(2));
  const CliRun r =
      Tune("--resume " + dir.string() + " --max-generations 2 --quiet", root() / "stderr.txt");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string warning =
      std::string("adaptune tune: warning: the checkpoint was written by ") + "adaptune " +
      kVersion + " of commit 0123456789ab, this is commit " + kGitCommit +
      ": the result records it (timing.resumed_from)\n";
  EXPECT_NE(r.err.find(warning), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(warning), r.err.rfind(warning)) << r.err;
  const Json res = Json::parse(ReadText((dir / "result.json").string()));
  EXPECT_EQ(res["timing"]["resumed"], true);
  EXPECT_EQ(res["timing"]["resumed_from"],
            (Json{{"version", kVersion}, {"git_commit", "0123456789ab"}}));
  // The checkpoint it leaves is this program's.
  const Json after = Json::parse(ReadText((dir / "checkpoint.json").string()));
  EXPECT_EQ(after["git_commit"], kGitCommit);
  EXPECT_EQ(after["state"]["generation"], 2);
}

TEST_F(Checkpoint, ResumeWithLimitsThatTheStatePassedIsRefused) {
  const fs::path dir = root() / "limits";
  fs::remove_all(dir);
  fs::copy(base_dir(), dir);
  const auto before = Snapshot(dir);
  const std::string file = (dir / "checkpoint.json").string();
  CliRun r = Tune("--resume " + dir.string() + " --max-generations 0", root() / "stderr.txt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(file + ": state.generation = 1 exceeds tuner.max_generations = 0 of the "
                              "resumed run (resume with --max-generations >= 1)"),
            std::string::npos)
      << r.err;
  r = Tune("--resume " + dir.string() + " --max-evaluations 10", root() / "stderr.txt");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(file + ": state.evaluations = 11 exceeds the resumed run's GA evaluation "
                              "budget 10"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(Snapshot(dir), before);
}

// --- the mutation test of the reader ------------------------------------------------------

// Offsets and lengths of the number tokens of a JSON text (outside strings).
std::vector<std::pair<size_t, size_t>> NumberTokens(const std::string& t) {
  std::vector<std::pair<size_t, size_t>> out;
  bool in_string = false;
  for (size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
      continue;
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t j = i + 1;
      while (j < t.size() && std::strchr("0123456789.eE+-", t[j])) ++j;
      out.push_back({i, j - i});
      i = j - 1;
    }
  }
  return out;
}

// Every value of a JSON tree with its JSON pointer.
void Pointers(const Json& j, const std::string& at, std::vector<std::string>* out) {
  out->push_back(at);
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) {
      std::string key;  // escaped as RFC 6901 says
      for (char c : it.key()) key += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
      Pointers(it.value(), at + "/" + key, out);
    }
  else if (j.is_array())
    for (size_t i = 0; i < j.size(); ++i) Pointers(j[i], at + "/" + std::to_string(i), out);
}

TEST_F(Checkpoint, MutatedInputsAreReadOrRefusedNeverCrashOrHang) {
  const std::string base_t = InProcessText();
  const Json base_j = Json::parse(base_t);
  const auto numbers = NumberTokens(base_t);
  std::vector<std::string> pointers;
  Pointers(base_j, "", &pointers);
  pointers.erase(pointers.begin());  // not the root
  std::vector<std::string> state_pointers;
  for (const auto& p : pointers)
    if (p.rfind("/state", 0) == 0 || p.rfind("/config/tuner", 0) == 0) state_pointers.push_back(p);
  ASSERT_GT(numbers.size(), 100u);

  std::mt19937_64 rng(20261215);
  auto below = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  const std::vector<std::string> replacements = {"-1",
                                                 "0",
                                                 "-0",
                                                 "1",
                                                 "2",
                                                 "0.5",
                                                 "1e12",
                                                 "1000000000000",
                                                 "2147483648",
                                                 "4294967296",
                                                 "9007199254740993",
                                                 "18446744073709551616",
                                                 "-9223372036854775809",
                                                 "1e308",
                                                 "1e999",
                                                 "-1e999",
                                                 "\"nan\"",
                                                 "\"inf\"",
                                                 "\"-inf\"",
                                                 "nan",
                                                 "true",
                                                 "null",
                                                 "\"x\"",
                                                 "[]",
                                                 "{}",
                                                 "3.0",
                                                 "1e-320"};
  const std::string inserts = "{}[]\",:-0123456789.eE ntfa\\";

  struct Input {
    std::string kind;
    std::string text;
  };
  std::vector<Input> inputs;
  // A numeric edit of every number of the file.
  for (const auto& [at, len] : numbers) {
    std::string t = base_t;
    std::string rep = replacements[below(replacements.size())];
    if (below(3) == 0) {  // or a small change of the value itself
      const double v = std::strtod(base_t.substr(at, len).c_str(), nullptr);
      rep = Json(below(2) ? v + 1 : v * (1 + 1e-15)).dump();
    }
    t.replace(at, len, rep);
    inputs.push_back({"number", t});
  }
  for (int k = 0; k < 1200; ++k) {
    std::string t = base_t;
    switch (k % 7) {
      case 0: {  // a bit flip
        const size_t i = below(t.size());
        t[i] = static_cast<char>(t[i] ^ (1 << below(8)));
        inputs.push_back({"bit flip", t});
        break;
      }
      case 1:  // a deletion of 1..8 bytes
        t.erase(below(t.size()), 1 + below(8));
        inputs.push_back({"deletion", t});
        break;
      case 2:  // an insertion
        t.insert(below(t.size() + 1), 1,
                 below(4) ? inserts[below(inserts.size())] : static_cast<char>(below(256)));
        inputs.push_back({"insertion", t});
        break;
      case 3:  // a truncation
        t.resize(below(t.size()));
        inputs.push_back({"truncation", t});
        break;
      case 4: {  // a key or element deletion (in the state or the tuner options mostly)
        Json j = base_j;
        const auto& ps = below(4) ? state_pointers : pointers;
        const Json::json_pointer p(ps[below(ps.size())]);
        Json& parent = j[p.parent_pointer()];
        if (parent.is_object())
          parent.erase(p.back());
        else
          parent.erase(std::stoul(p.back()));
        inputs.push_back({"key deletion", j.dump(2)});
        break;
      }
      case 5: {  // a type swap
        Json j = base_j;
        const auto& ps = below(4) ? state_pointers : pointers;
        const std::vector<Json> swaps = {Json(),        Json(true),     Json("1"),
                                         Json(1),       Json(-1),       Json(0.5),
                                         Json::array(), Json::object(), Json::array({1, 2})};
        j[Json::json_pointer(ps[below(ps.size())])] = swaps[below(swaps.size())];
        inputs.push_back({"type swap", j.dump(2)});
        break;
      }
      case 6: {  // a duplicated or dropped array element of the state
        Json j = base_j;
        const Json::json_pointer p(state_pointers[below(state_pointers.size())]);
        Json& v = j[p];
        if (v.is_array() && !v.empty()) {
          if (below(2))
            v.push_back(v[below(v.size())]);
          else
            v.erase(below(v.size()));
        } else {
          j[p.parent_pointer()] = Json::array();
        }
        inputs.push_back({"array edit", j.dump(2)});
        break;
      }
    }
  }

  // A hang fails the test (and stops the process) instead of blocking the suite.
  std::atomic<long> progress{0};
  std::atomic<bool> done{false};
  struct Join {
    std::atomic<bool>& done;
    std::thread t;
    ~Join() {
      done = true;
      t.join();
    }
  };
  Join watchdog{
      done, std::thread([&] {
        long last = -1;
        auto since = std::chrono::steady_clock::now();
        while (!done) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
          const long now = progress;
          if (now != last) {
            last = now;
            since = std::chrono::steady_clock::now();
          } else if (std::chrono::steady_clock::now() - since > std::chrono::seconds(20)) {
            std::cerr << "ReadCheckpoint hangs on mutated input " << now << "\n";
            std::_Exit(3);
          }
        }
      })};

  const Tuning base_tuning(ParseConfig(base_j["config"]), ControllerKind::kL1, 1);
  std::map<std::string, int> outcomes;
  long total = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const Input& in : inputs) {
    // Each input as is (the checksum must catch it) and resealed, as by someone who
    // recomputes the checksum (the field checks must catch it).
    std::vector<std::pair<bool, std::string>> variants = {{false, in.text}};
    try {
      Json j = Json::parse(in.text);
      if (j.is_object()) variants.push_back({true, SealCheckpoint(j).dump(1)});
    } catch (const Json::exception&) {
    }
    for (const auto& [resealed, text] : variants) {
      ++total;
      ++progress;
      const std::string mode = resealed ? "resealed" : "as is";
      try {
        const ResumePoint r = ReadCheckpoint(text, "checkpoint.json");
        ++outcomes[mode + ": accepted"];
        if (!resealed) {
          // Without a new checksum only a change of form (not of any value) is accepted.
          EXPECT_EQ(Json::parse(text), base_j) << in.kind << ": accepted a changed checkpoint";
        }
        // What was accepted is safe to resume: the invariants Evolve relies on.
        std::optional<Tuning> own;
        const Tuning& t = r.config == base_j["config"] && r.kind == ControllerKind::kL1
                              ? base_tuning
                              : own.emplace(ParseConfig(r.config), r.kind, 1);
        const Bounds b = t.problem().Bounds();
        EXPECT_EQ(static_cast<int>(r.state.population.size()), t.ga_options().population);
        for (const auto& ind : r.state.population) {
          ASSERT_EQ(static_cast<int>(ind.x.size()), b.size());
          for (int i = 0; i < b.size(); ++i)
            EXPECT_TRUE(ind.x[i] >= b.lower[i] && ind.x[i] <= b.upper[i]);
        }
        EXPECT_LE(r.state.generation, t.ga_options().max_generations);
        EXPECT_EQ(r.state.log.size(), static_cast<size_t>(r.state.generation) + 1);
        EXPECT_TRUE(std::isfinite(r.state.elapsed_s) && r.state.elapsed_s >= 0);
        Rng check(0);
        EXPECT_NO_THROW(check.SetState(r.state.rng));
        EXPECT_NO_THROW(CheckResumable(r.state, t, "checkpoint.json"));
      } catch (const ConfigError& e) {
        const std::string msg = e.what();
        EXPECT_EQ(msg.rfind("checkpoint.json: ", 0), 0u) << msg;
        EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
        // Grouped by the top-level field (state.<member> for the state).
        const std::string& p = e.path();
        const size_t cut = p.find_first_of(".[", p.rfind("state.", 0) == 0 ? 6 : 0);
        const std::string field = p.substr(0, cut);
        ++outcomes[mode + ": refused at " + field];
      } catch (const std::exception& e) {
        ADD_FAILURE() << in.kind << " (" << mode << "): " << typeid(e).name() << ": " << e.what();
        ++outcomes[mode + ": OTHER EXCEPTION"];
      }
    }
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "mutation test: " << inputs.size() << " mutations, " << total << " inputs in "
            << secs << " s\n";
  for (const auto& [k, v] : outcomes) std::cout << "  " << v << "  " << k << "\n";
  RecordProperty("inputs", static_cast<int>(total));
  RecordProperty("mutations", static_cast<int>(inputs.size()));
  EXPECT_GE(total, 2000);
  // The reader was reached past the checksum: resealed inputs were refused by field checks.
  int by_fields = 0;
  for (const auto& [k, v] : outcomes)
    if (k.rfind("resealed: refused at ", 0) == 0) by_fields += v;
  EXPECT_GT(by_fields, 500);
}

// --- a real kill -9 ---------------------------------------------------------------------

int StateGeneration(const fs::path& cp) {
  try {
    return Json::parse(ReadText(cp.string())).at("state").at("generation").get<int>();
  } catch (const std::exception&) {
    return -1;  // not there yet
  }
}

TEST_F(Checkpoint, TuneKilledWithSigkillAndResumedEqualsUninterrupted) {
  const std::string gens = testing::CiProfile() ? "4" : "8";
  const std::string common =
      "--config " + PaperConfigPath() + " " + kTiny + " --max-generations " + gens;
  const fs::path full = root() / "kill_full", part = root() / "kill_part";
  const CliRun r = Tune(common + " --out " + full.string(), root() / "kill_full_err.txt");
  ASSERT_EQ(r.code, 0) << r.err;

  const std::string cmd =
      std::string(ADAPTUNE_BINARY) + " tune " + common + " --out " + part.string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", ("exec " + cmd + " > /dev/null 2>&1").c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  int generation = -1;
  while (generation < 1 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    generation = StateGeneration(part / "checkpoint.json");
  }
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
      << "the run ended before it was killed";
  ASSERT_GE(generation, 1);
  const int killed_at = StateGeneration(part / "checkpoint.json");
  EXPECT_LT(killed_at, std::stoi(gens)) << "killed mid-run";
  EXPECT_FALSE(fs::exists(part / "result.json"));
  std::cout << "killed after generation " << killed_at << " of " << gens << "\n";

  const CliRun resumed =
      Tune("--resume " + part.string() + " --threads 2 --quiet", root() / "kill_resume_err.txt");
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  const Json a = WithoutTiming(ReadText((full / "result.json").string()));
  const Json b = WithoutTiming(ReadText((part / "result.json").string()));
  EXPECT_EQ(b["best"]["genes"], a["best"]["genes"]);
  EXPECT_EQ(b["best"]["J"], a["best"]["J"]);
  EXPECT_EQ(b.dump(), a.dump());
  EXPECT_EQ(ReadText((part / "history.csv").string()), ReadText((full / "history.csv").string()));
  EXPECT_EQ(WithoutTiming(ReadText((part / "checkpoint.json").string())),
            WithoutTiming(ReadText((full / "checkpoint.json").string())));
}

}  // namespace
}  // namespace adaptune::tuner
