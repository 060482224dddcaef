// Deterministic mutation tests of the config reader and the --set parser:
// thousands of seeded mutations of the paper case, each read the way the CLI reads it (strict
// JSON, ParseConfig and the section readers of map, tuner, frf and hq_criteria). Every outcome must
// be a valid case or a ConfigError (exit 2); any other exception (a library's, a logic error)
// fails. The counts are printed and recorded as test properties.
#include <gtest/gtest.h>

#include <iostream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "adaptune/evaluators/frequency_response.h"
#include "adaptune/evaluators/hq_criteria.h"
#include "adaptune/evaluators/robust_map.h"
#include "adaptune/src/config.h"
#include "adaptune/tuner/tune.h"
#include "tests/test_util.h"

namespace adaptune {
namespace {

// Reads a case text as `adaptune <cmd> --config F --set ...` does; returns "ok", "refused"
// (ConfigError), or the other exception's message prefixed with "BUG: ".
std::string ReadAsTheCliDoes(const std::string& text, const std::vector<std::string>& sets) {
  try {
    Json j = ParseJsonStrict(text, "--config", "mutated.json");
    for (const auto& s : sets) ApplyOverride(&j, s);
    const CaseConfig cfg = ParseConfig(j);
    ReadMapParams(cfg);
    tuner::ReadTunerOptions(cfg.tuner);
    ReadFrf(cfg);
    ReadHqParams(cfg);
    return "ok";
  } catch (const ConfigError&) {
    return "refused";
  } catch (const std::exception& e) {
    return std::string("BUG: ") + typeid(e).name() + ": " + e.what();
  }
}

const std::vector<std::string> kTokens{
    "1e400", "-1e400",    "-1",          "0",        "1e-300", "3000000000", "9007199254740993",
    "nan",   "inf",       "null",        "true",     "\"x\"",  "[]",         "{}",
    "[1,2]", "{\"a\":1}", "\"\\u0000\"", "\"\xff\"", "-0",     "1.5",        "2147483648"};

// Every dotted path of `j` (objects and array elements), for --set.
void Paths(const Json& j, const std::string& prefix, std::vector<std::string>* out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string p = prefix.empty() ? it.key() : prefix + "." + it.key();
      out->push_back(p);
      Paths(*it, p, out);
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) {
      const std::string p = prefix + "[" + std::to_string(i) + "]";
      out->push_back(p);
      Paths(j[i], p, out);
    }
  }
}

struct Tally {
  std::map<std::string, int> outcomes;
  std::vector<std::string> bugs;
  int total = 0;
  void Add(const std::string& outcome, const std::string& input) {
    ++total;
    if (outcome.rfind("BUG: ", 0) == 0) {
      ++outcomes["bug"];
      if (bugs.size() < 10) bugs.push_back(outcome + "\n  input: " + input.substr(0, 300));
    } else {
      ++outcomes[outcome];
    }
  }
  void Report(const char* what) const {
    std::cout << what << ": " << total << " mutated inputs:";
    for (const auto& [k, n] : outcomes) std::cout << " " << k << " " << n;
    std::cout << "\n";
    ::testing::Test::RecordProperty(std::string(what) + "_inputs", total);
    for (const auto& b : bugs) ADD_FAILURE() << b;
  }
};

TEST(ConfigMutation, EveryMutatedConfigFileIsAValidCaseOrAnExitTwo) {
  const std::string paper = testing::ReadText(testing::PaperConfigPath());
  ASSERT_EQ(ReadAsTheCliDoes(paper, {}), "ok");
  std::mt19937_64 rng(20261215);
  const auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  const std::string chars = "{}[]\",:0123456789eE.-+ a\xff\n";
  Tally tally;
  for (int i = 0; i < 3000; ++i) {
    std::string t = paper;
    const int edits = 1 + static_cast<int>(pick(3));
    for (int e = 0; e < edits && !t.empty(); ++e) {
      const size_t at = pick(t.size());
      switch (pick(6)) {
        case 0:  // one byte replaced
          t[at] = chars[pick(chars.size())];
          break;
        case 1:  // a stretch deleted
          t.erase(at, 1 + pick(40));
          break;
        case 2:  // a stretch duplicated (duplicate keys, ragged arrays)
          t.insert(at, t.substr(at, 1 + pick(60)));
          break;
        case 3:  // a token inserted
          t.insert(at, kTokens[pick(kTokens.size())]);
          break;
        case 4: {  // a number replaced by a token
          const size_t d = t.find_first_of("0123456789", at);
          if (d == std::string::npos) break;
          const size_t end = t.find_first_not_of("0123456789.eE+-", d);
          t.replace(d, (end == std::string::npos ? t.size() : end) - d,
                    kTokens[pick(kTokens.size())]);
          break;
        }
        default:  // truncated
          t.resize(at);
      }
    }
    tally.Add(ReadAsTheCliDoes(t, {}), t);
  }
  tally.Report("config_file");
  EXPECT_GE(tally.total, 2000);
  // Not vacuous: some mutations are harmless, most are refused.
  EXPECT_GT(tally.outcomes["ok"], 0);
  EXPECT_GT(tally.outcomes["refused"], tally.total / 2);
}

TEST(ConfigMutation, EveryMutatedSetIsAValidCaseOrAnExitTwo) {
  const std::string paper = testing::ReadText(testing::PaperConfigPath());
  std::vector<std::string> paths;
  Paths(ReadJsonFile(testing::PaperConfigPath()), "", &paths);
  ASSERT_GT(paths.size(), 100u);
  std::mt19937_64 rng(4242);
  const auto pick = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  const std::string path_chars = ".[]x0 $_\xff";
  Tally tally;
  for (int i = 0; i < 3000; ++i) {
    std::string path = paths[pick(paths.size())];
    if (pick(3) == 0) path.insert(pick(path.size() + 1), 1, path_chars[pick(path_chars.size())]);
    std::string value = kTokens[pick(kTokens.size())];
    if (pick(4) == 0) value = std::to_string(static_cast<double>(rng() % 2000001) / 1000.0 - 1000);
    if (pick(6) == 0) value = "abc";
    const std::string set = pick(50) == 0 ? value : path + "=" + value;
    tally.Add(ReadAsTheCliDoes(paper, {set}), set);
  }
  tally.Report("set");
  EXPECT_GE(tally.total, 2000);
  EXPECT_GT(tally.outcomes["ok"], 0);
  EXPECT_GT(tally.outcomes["refused"], 0);
}

}  // namespace
}  // namespace adaptune
