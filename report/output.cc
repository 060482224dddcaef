#include "report/output.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "adaptune/version.h"

extern char** environ;  // for posix_spawnp: gnuplot inherits the environment

namespace adaptune {

namespace fs = std::filesystem;

Json Provenance(const CaseConfig& cfg) {
  return Json{{"program", "adaptune"},
              {"version", kVersion},
              {"git_commit", kGitCommit},
              {"config", cfg.resolved}};
}

OutputDir::OutputDir(std::string path) : dir_(std::move(path)) {
  RequireThat(!dir_.empty(), "--out", "an output directory is required");
  std::error_code ec;
  RequireThat(!fs::exists(dir_, ec) || fs::is_directory(dir_, ec), "--out",
              "\"" + dir_ + "\" exists and is not a directory");
}

void OutputDir::Create() const {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("cannot create " + dir_ + ": " + ec.message());
}

std::string OutputDir::Path(const std::string& name) const {
  return (fs::path(dir_) / name).string();
}

void OutputDir::WriteText(const std::string& name, const std::string& content) const {
  WriteFileAtomic(Path(name), content);
}

void OutputDir::WriteJson(const std::string& name, const Json& j) const {
  WriteText(name, j.dump(2) + "\n");
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp);
    out << content;
    out.flush();
    if (!out) throw std::runtime_error("write failed: " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

std::string Sig(double v, int digits) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

void RunGnuplot(const std::string& script, const std::string& work_dir,
                const std::vector<std::string>& figures) {
  // The script goes to a temporary file of a unique name (two plots may share a directory),
  // and gnuplot is started without a shell, the file's path as its one argument.
  std::string path = (fs::path(work_dir) / ".plot-XXXXXX.gp").string();
  const int fd = mkstemps(path.data(), 3);
  if (fd < 0) throw std::runtime_error("cannot create a gnuplot script in " + work_dir);
  bool written = true;
  for (size_t done = 0; done < script.size();) {
    const ssize_t n = write(fd, script.data() + done, script.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      written = false;
      break;
    }
    done += static_cast<size_t>(n);
  }
  close(fd);
  const auto cleanup = [&] {
    std::error_code ec;
    fs::remove(path, ec);
    for (const auto& f : figures) fs::remove(f + ".tmp", ec);
  };
  if (!written) {
    cleanup();
    throw std::runtime_error("cannot write the gnuplot script " + path);
  }
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) {
    cleanup();
    throw std::runtime_error("cannot create a pipe for gnuplot");
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  posix_spawn_file_actions_addclose(&actions, out[1]);
  std::string program = "gnuplot";
  char* argv[] = {program.data(), path.data(), nullptr};
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  std::string output;
  char buf[512];
  for (;;) {
    const ssize_t n = read(out[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    output.append(buf, static_cast<size_t>(n));
  }
  close(out[0]);
  int status = 0;
  bool waited = false;
  if (spawned == 0) {
    pid_t w;
    while ((w = waitpid(pid, &status, 0)) < 0 && errno == EINTR) {
    }
    waited = w == pid;
  }
  const bool ok = waited && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!ok) {
    cleanup();
    throw std::runtime_error(spawned != 0
                                 ? "cannot start gnuplot (is it installed? scripts/install-deps.sh)"
                                 : "gnuplot failed: " + output);
  }
  std::error_code ec;
  fs::remove(path, ec);
  // A figure is renamed into place only if gnuplot wrote it.
  for (const auto& f : figures)
    if (!fs::exists(f + ".tmp") || fs::file_size(f + ".tmp") == 0) {
      cleanup();
      throw std::runtime_error("gnuplot did not write " + f);
    }
  for (const auto& f : figures) fs::rename(f + ".tmp", f);
}

}  // namespace adaptune
