#pragma once
// Helpers shared by the tests: the paper case, running the CLI, temporary directories.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "adaptune/src/config.h"
#include "adaptune/src/controllers/l1.h"
#include "adaptune/src/controllers/mrac.h"
#include "adaptune/src/controllers/registry.h"
#include "adaptune/src/transfer_function.h"

extern char** environ;  // for posix_spawn: the CLI inherits the environment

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

/// Runs the program `argv[0]` (searched in PATH) with the argument vector `argv`, without a
/// shell (posix_spawnp: no byte of an argument is interpreted), in the working directory `cwd`
/// (empty: this process's) with standard input /dev/null, capturing stdout and stderr together.
inline CliResult RunProgram(std::vector<std::string> argv, const std::string& cwd = "") {
  CliResult r{-1, ""};
  int fds[2];
  if (argv.empty() || pipe2(fds, O_CLOEXEC) != 0) return r;
  std::vector<char*> ptrs;
  for (auto& a : argv) ptrs.push_back(a.data());
  ptrs.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  if (!cwd.empty()) posix_spawn_file_actions_addchdir_np(&actions, cwd.c_str());
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, ptrs[0], &actions, nullptr, ptrs.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    r.output.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  if (spawned != 0) return r;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs `adaptune <args...>` without a shell (RunProgram), in `cwd` (empty: this process's).
inline CliResult RunArgv(const std::vector<std::string>& args, const std::string& cwd = "") {
  std::vector<std::string> argv{ADAPTUNE_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProgram(std::move(argv), cwd);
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
