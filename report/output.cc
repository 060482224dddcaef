#include "adaptune/report/output.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "adaptune/report/interrupt.h"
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

void StampResult(Json* j, const std::string& format, double wall_time_s) {
  (*j)["format"] = format;
  (*j)["version"] = kVersion;
  Json& timing = (*j)["timing"];
  if (!timing.is_object()) timing = Json::object();
  timing["wall_time_s"] = wall_time_s;
}

OutputDir::OutputDir(std::string path) : dir_(std::move(path)) {
  RequireThat(!dir_.empty(), "--out", "an output directory is required");
  std::error_code ec;
  RequireThat(!fs::exists(dir_, ec) || fs::is_directory(dir_, ec), "--out",
              "\"" + dir_ + "\" exists and is not a directory");
  if (fs::exists(dir_, ec)) return;
  // The directory is created only after the work: whether it can be is checked now. Its
  // nearest existing ancestor must be a directory this process may create entries in.
  fs::path ancestor = fs::path(dir_).parent_path();
  while (!ancestor.empty() && !fs::exists(ancestor, ec)) ancestor = ancestor.parent_path();
  if (ancestor.empty()) ancestor = ".";
  RequireThat(
      fs::is_directory(ancestor, ec), "--out",
      "\"" + dir_ + "\" cannot be created: \"" + ancestor.string() + "\" is not a directory");
  RequireThat(access(ancestor.c_str(), W_OK | X_OK) == 0, "--out",
              "\"" + dir_ + "\" cannot be created: \"" + ancestor.string() + "\" is not writable");
}

OutputDir::~OutputDir() {
  if (lock_fd_ >= 0) close(lock_fd_);
}

void OutputDir::Create() const {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw ConfigError("--out", "--out: cannot create " + dir_ + ": " + ec.message());
  if (lock_fd_ >= 0) return;
  const std::string lock = Path(kLockFile);
  const int fd = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot create the lock file " + lock);
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    char buf[32] = {0};
    const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
    close(fd);
    const std::string pid = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string("?");
    throw ConfigError("--out", "--out: " + dir_ + " is being written by another adaptune process " +
                                   "(pid " + pid.substr(0, pid.find('\n')) +
                                   "); wait for it to finish or choose another directory");
  }
  const std::string pid = std::to_string(getpid()) + "\n";
  if (ftruncate(fd, 0) != 0 || pwrite(fd, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message of a refused second writer; the lock is what counts.
  }
  lock_fd_ = fd;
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

namespace {

// Writes all of `data` to `fd`, retrying after signals; "" on success, else why not.
std::string WriteAll(int fd, const std::string& data) {
  for (size_t done = 0; done < data.size();) {
    const ssize_t n = write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return n < 0 ? std::strerror(errno) : "no progress";
    done += static_cast<size_t>(n);
  }
  return "";
}

}  // namespace

void WriteFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  const ScopedTempFile guard(tmp);
  const auto fail = [&](const std::string& what) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw std::runtime_error(what);
  };
  const int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  const std::string why = WriteAll(fd, content);
  if (!why.empty()) {
    close(fd);
    fail("write failed: " + tmp + ": " + why);
  }
  if (close(fd) != 0) fail("write failed: " + tmp + ": " + std::strerror(errno));
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail("cannot rename " + tmp + " to " + path + ": " + ec.message());
}

std::string Sig(double v, int digits) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

namespace {
// The bytes GnuplotString writes as octal escapes: the quotes (a single-quoted string ends at a
// quote, and gnuplot's macro expansion toggles its "inside single quotes" state at every ' even
// within double quotes), the backquote and @ (command and macro substitution), and the control
// characters (a newline ends the line).
bool Escaped(unsigned char c) {
  return c < 0x20 || c == 0x7f || c == '\'' || c == '"' || c == '`' || c == '@';
}
}  // namespace

std::string ShellQuote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_-.,/:=+") == std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string GnuplotString(const std::string& s) {
  if (s.find('\0') != std::string::npos)
    throw std::invalid_argument("a gnuplot string cannot hold a NUL byte");
  if (s.empty()) return "''";
  std::string q;
  for (size_t i = 0; i < s.size();) {
    const bool escaped = Escaped(static_cast<unsigned char>(s[i]));
    if (!q.empty()) q += '.';
    q += escaped ? '"' : '\'';
    for (; i < s.size() && Escaped(static_cast<unsigned char>(s[i])) == escaped; ++i) {
      if (escaped) {
        char oct[5];
        std::snprintf(oct, sizeof oct, "\\%03o", static_cast<unsigned char>(s[i]));
        q += oct;
      } else {
        q += s[i];
      }
    }
    q += escaped ? '"' : '\'';
  }
  return q;
}

std::string GnuplotFile(const std::string& path) {
  if (path.empty()) throw std::invalid_argument("a gnuplot file name cannot be empty");
  return GnuplotString(path.front() == '/' ? path : "./" + path);
}

std::string FigureDefect(const std::string& path) {
  std::string format = path;
  if (format.size() > 4 && format.compare(format.size() - 4, 4, ".tmp") == 0)
    format.resize(format.size() - 4);
  format = fs::path(format).extension().string();
  if (format != ".svg" && format != ".png") return "not a .svg or .png figure";
  std::ifstream in(path, std::ios::binary);
  if (!in) return "missing";
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return "unreadable";
  if (data.empty()) return "empty";
  if (format == ".svg") {
    const size_t first = data.find_first_not_of(" \t\r\n");
    if (first == std::string::npos ||
        (data.compare(first, 5, "<?xml") != 0 && data.compare(first, 4, "<svg") != 0))
      return "not an SVG document (no <?xml or <svg at the start)";
    const size_t last = data.find_last_not_of(" \t\r\n");
    const std::string end = "</svg>";
    if (last + 1 < end.size() || data.compare(last + 1 - end.size(), end.size(), end) != 0)
      return "incomplete SVG (does not end with </svg>)";
    return "";
  }
  static const std::string signature("\x89PNG\r\n\x1a\n", 8);
  // The last chunk: length 0, type IEND, the CRC of "IEND".
  static const std::string iend("\0\0\0\0IEND\xae\x42\x60\x82", 12);
  if (data.compare(0, signature.size(), signature) != 0) return "not a PNG (no PNG signature)";
  if (data.size() < signature.size() + iend.size() ||
      data.compare(data.size() - iend.size(), iend.size(), iend) != 0)
    return "incomplete PNG (does not end with an IEND chunk)";
  return "";
}

void RunGnuplot(const std::string& script, const std::string& work_dir,
                const std::vector<std::string>& figures) {
  std::string names;
  for (const auto& f : figures) names += (names.empty() ? "" : ", ") + f;
  // A figure's temporary left by an earlier run must not pass for this run's.
  for (const auto& f : figures) {
    std::error_code ec;
    fs::remove(f + ".tmp", ec);
  }
  // The script goes to a temporary file of a unique name (two plots may share a directory),
  // and gnuplot is started without a shell, the file's path as its one argument ("./" before a
  // relative path, so that it cannot be read as an option such as -e or as - for stdin).
  std::string path = (fs::path(work_dir) / ".plot-XXXXXX.gp").string();
  if (path.front() != '/') path = "./" + path;
  const int fd = mkstemps(path.data(), 3);
  if (fd < 0) throw std::runtime_error("cannot create a gnuplot script in " + work_dir);
  // An interrupt removes the script and every figure's temporary, and ends gnuplot.
  const ScopedTempFile script_guard(path);
  std::vector<std::unique_ptr<ScopedTempFile>> figure_guards;
  for (const auto& f : figures)
    figure_guards.push_back(std::make_unique<ScopedTempFile>(f + ".tmp"));
  const bool written = WriteAll(fd, script).empty();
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
  // Nothing in a script reads standard input ('-' cannot be named: GnuplotFile); /dev/null all
  // the same, so that gnuplot can never wait on the caller's terminal.
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  posix_spawn_file_actions_addclose(&actions, out[1]);
  std::string program = "gnuplot";
  char* argv[] = {program.data(), path.data(), nullptr};
  pid_t pid = 0;
  std::optional<ScopedChild> child;
  int spawned = 0;
  {
    // Blocked while gnuplot is started and registered; gnuplot gets the caller's mask back.
    const SpawnGuard guard;
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    posix_spawnattr_setsigmask(&attr, &guard.child_mask());
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
    spawned = posix_spawnp(&pid, "gnuplot", &actions, &attr, argv, environ);
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&actions);
    if (spawned == 0) child.emplace(pid);
  }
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
  if (spawned == 0) waited = WaitChild(pid, &status) == pid;
  child.reset();
  if (spawned != 0) {
    cleanup();
    throw std::runtime_error("cannot start gnuplot to draw " + names +
                             " (is it installed? scripts/install-deps.sh)");
  }
  if (!waited || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    cleanup();
    const std::string how = !waited ? std::string("could not be waited for")
                            : WIFSIGNALED(status)
                                ? "was killed by signal " + std::to_string(WTERMSIG(status))
                                : "exited with status " + std::to_string(WEXITSTATUS(status));
    throw std::runtime_error("gnuplot " + how + " drawing " + names + ": " + output);
  }
  std::error_code ec;
  fs::remove(path, ec);
  // A figure is renamed into place only if gnuplot wrote all of it.
  for (const auto& f : figures) {
    const std::string defect = FigureDefect(f + ".tmp");
    if (!defect.empty()) {
      cleanup();
      throw std::runtime_error("gnuplot did not write the figure " + f + " completely (" + f +
                               ".tmp: " + defect + ")");
    }
  }
  for (const auto& f : figures) {
    fs::rename(f + ".tmp", f, ec);
    if (ec) {
      cleanup();
      throw std::runtime_error("cannot rename " + f + ".tmp to " + f + ": " + ec.message());
    }
  }
}

std::vector<std::string> DrawPngAndSvg(
    const OutputDir& out, const std::vector<std::pair<std::string, std::string>>& figures,
    const std::string& size) {
  std::ostringstream g;
  std::vector<std::string> files, paths;
  for (const auto& [name, body] : figures) {
    g << "set terminal pngcairo size " << size << " font 'Sans,10'\nset output "
      << GnuplotFile(out.Path(name + ".png.tmp")) << "\n"
      << body << "set output\n"
      << "set terminal svg size " << size << " dynamic font 'Sans,10'\nset output "
      << GnuplotFile(out.Path(name + ".svg.tmp")) << "\n"
      << body << "set output\n";
    for (const char* ext : {".png", ".svg"}) {
      files.push_back(name + ext);
      paths.push_back(out.Path(files.back()));
    }
  }
  RunGnuplot(g.str(), out.dir(), paths);
  return files;
}

}  // namespace adaptune
