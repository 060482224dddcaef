#pragma once
// Helpers shared by the tests: the paper case, running the CLI, temporary directories.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "src/config.h"
#include "src/controllers/l1.h"
#include "src/controllers/mrac.h"
#include "src/controllers/registry.h"
#include "src/transfer_function.h"

namespace adaptune::testing {

inline std::string PaperConfigPath() { return std::string(ADAPTUNE_CONFIG_DIR) + "/paper.json"; }
/// The paper case, with `--set`-style overrides.
inline CaseConfig PaperCase(const std::vector<std::string>& sets = {}) {
  return LoadConfig(PaperConfigPath(), sets);
}
inline Json PaperJson() { return ReadJsonFile(PaperConfigPath()); }

/// The adaptive-law gains of MRAC and the parameters of L1 in a parsed case.
inline AdaptiveParams& MracOf(CaseConfig& c) { return ParamsOf<controllers::Mrac>(&c).adapt; }
inline const AdaptiveParams& MracOf(const CaseConfig& c) {
  return ParamsOf<controllers::Mrac>(c).adapt;
}
inline L1Params& L1Of(CaseConfig& c) { return ParamsOf<controllers::L1>(&c); }
inline const L1Params& L1Of(const CaseConfig& c) { return ParamsOf<controllers::L1>(c); }

/// True when the reduced CI profile is selected (ADAPTUNE_PROFILE=ci).
inline bool CiProfile() {
  const char* p = std::getenv("ADAPTUNE_PROFILE");
  return p != nullptr && std::string(p) == "ci";
}

/// A fresh empty directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ =
        std::filesystem::temp_directory_path() /
        ("adaptune-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter()++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string str() const { return path_.string(); }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::filesystem::path path_;
};

struct CliResult {
  int exit_code;
  std::string output;  // stdout and stderr together
};

/// Runs `adaptune <args>` through the shell, capturing the output.
inline CliResult RunCli(const std::string& args) {
  const std::string cmd = std::string(ADAPTUNE_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  CliResult r{-1, ""};
  if (!pipe) return r;
  char buf[4096];
  while (fgets(buf, sizeof buf, pipe)) r.output += buf;
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs `adaptune <args>` through the shell (args may carry redirections); the exit code.
inline int RunShell(const std::string& args) {
  const int status = std::system((std::string(ADAPTUNE_BINARY) + " " + args).c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// A transfer function's state-space model.
inline StateSpace Tf(std::vector<double> num, std::vector<double> den) {
  return ToStateSpace(TransferFunction{std::move(num), std::move(den)});
}

/// Writes `j` to a file in `dir` and returns its path.
inline std::string WriteJson(const TempDir& dir, const std::string& name, const Json& j) {
  const std::string p = dir / name;
  std::ofstream(p) << j.dump(2);
  return p;
}

inline std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace adaptune::testing
