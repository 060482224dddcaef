// Interrupted runs and shared output directories: SIGTERM or SIGINT to
// reproduce, map or tune ends their children and leaves no temporary file; reproduce leaves a
// directory named DIR.incomplete, never a DIR that looks finished; a second writer of the same
// --out is refused; a failed write removes its temporary.
#include "adaptune/report/interrupt.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "adaptune/report/output.h"
#include "tests/test_util.h"

extern char** environ;

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::PaperConfigPath;
using testing::TempDir;

pid_t Spawn(const std::vector<std::string>& args, const std::string& log,
            const std::string& path_prefix = "") {
  std::vector<std::string> all{ADAPTUNE_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  // The environment, with `path_prefix` before PATH (a stand-in gnuplot).
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (path_prefix.empty() || std::string(*e).rfind("PATH=", 0) != 0) env.push_back(*e);
  if (!path_prefix.empty()) {
    const char* path = std::getenv("PATH");
    env.push_back("PATH=" + path_prefix + ":" + (path ? path : "/usr/bin:/bin"));
  }
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data()), 0);
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

// Every live process whose working directory or command line lies under `dir`.
std::vector<std::string> ProcessesUnder(const std::string& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code ec;
    const std::string cwd = fs::read_symlink(e.path() / "cwd", ec).string();
    std::string cmd = testing::ReadText((e.path() / "cmdline").string());
    for (char& c : cmd) c = c == '\0' ? ' ' : c;
    if (cwd.rfind(dir, 0) == 0 || cmd.find(dir) != std::string::npos)
      found.push_back(name + " (cwd " + cwd + "): " + cmd);
  }
  return found;
}

std::vector<std::string> Temporaries(const std::string& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return found;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string n = e.path().filename();
    if ((n.size() > 4 && n.compare(n.size() - 4, 4, ".tmp") == 0) || n.rfind(".plot-", 0) == 0)
      found.push_back(e.path());
  }
  return found;
}

// The children of `pid` (from /proc/*/stat).
std::vector<pid_t> ChildrenOf(pid_t pid) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = testing::ReadText((e.path() / "stat").string());
    const size_t close = stat.rfind(')');
    if (close == std::string::npos) continue;
    int ppid = 0;
    char state = 0;
    if (std::sscanf(stat.c_str() + close + 1, " %c %d", &state, &ppid) == 2 && ppid == pid)
      out.push_back(std::stoi(name));
  }
  return out;
}

// The first entry, or "" (for failure messages: never index an empty list).
std::string First(const std::vector<std::string>& v) { return v.empty() ? "" : v.front(); }

// Waits up to `seconds` for `ready`; false on timeout.
template <class F>
bool WaitFor(F ready, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

int WaitSignal(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFSIGNALED(status) ? WTERMSIG(status) : -WEXITSTATUS(status);
}

TEST(Interrupt, ReproduceEndsItsRunningStageAndLeavesAnIncompleteDirectory) {
  for (int sig : {SIGTERM, SIGINT}) {
    SCOPED_TRACE(strsignal(sig));
    TempDir tmp("interrupt-reproduce");
    const std::string out = tmp / "run";
    const pid_t pid = Spawn({"reproduce", "--config", PaperConfigPath(), "--profile", "quick",
                             "--threads", "2", "--out", out},
                            tmp / "log.txt");
    // Interrupted while a tuning stage runs (a child adaptune with a checkpoint under way).
    ASSERT_TRUE(WaitFor(
        [&] {
          return !ChildrenOf(pid).empty() &&
                 fs::exists(out + ".incomplete/tune_mrac_seed1/history.csv");
        },
        60))
        << testing::ReadText(tmp / "log.txt");
    const std::vector<pid_t> stages = ChildrenOf(pid);
    kill(pid, sig);
    EXPECT_EQ(WaitSignal(pid), sig) << "reproduce dies by the signal";
    for (pid_t s : stages) EXPECT_NE(kill(s, 0), 0) << "stage " << s << " still running";
    EXPECT_TRUE(ProcessesUnder(out).empty()) << First(ProcessesUnder(out));
    EXPECT_TRUE(Temporaries(out + ".incomplete").empty())
        << First(Temporaries(out + ".incomplete"));
    EXPECT_FALSE(fs::exists(out)) << "an interrupted reproduce must not look finished";
    EXPECT_TRUE(fs::exists(out + ".incomplete/config.json"));
  }
}

TEST(Interrupt, MapAndTuneEndCleanlyOnSigterm) {
  TempDir tmp("interrupt-map");
  struct Case {
    std::vector<std::string> args;
    std::string out, started;  // a file that shows the work is under way
  };
  const std::string map_out = tmp / "map", tune_out = tmp / "tune";
  const std::vector<Case> cases{
      {{"map", "--config", PaperConfigPath(), "--axis", "plant.Ma=-1:0.5:40", "--axis",
        "plant.Mq=-1.5:0:40", "--threads", "2", "--out", map_out},
       map_out,
       ""},
      {{"tune", "--config", PaperConfigPath(), "--controller", "mrac", "--population", "16",
        "--max-generations", "30", "--threads", "2", "--plot", "--out", tune_out},
       tune_out,
       tune_out + "/checkpoint.json"}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args[0]);
    const pid_t pid = Spawn(c.args, tmp / (c.args[0] + ".log"));
    if (c.started.empty())
      std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    else
      ASSERT_TRUE(WaitFor([&] { return fs::exists(c.started); }, 60));
    kill(pid, SIGTERM);
    EXPECT_EQ(WaitSignal(pid), SIGTERM) << testing::ReadText(tmp / (c.args[0] + ".log"));
    EXPECT_TRUE(ProcessesUnder(c.out).empty()) << First(ProcessesUnder(c.out));
    EXPECT_TRUE(Temporaries(c.out).empty()) << First(Temporaries(c.out));
  }
  // The interrupted tuning's checkpoint is whole (written to a temporary and renamed).
  EXPECT_NO_THROW(ReadJsonFile(tune_out + "/checkpoint.json"));
}

// Interrupted while gnuplot draws: a stand-in gnuplot that never finishes shows the moment
// deterministically; SIGTERM to map ends it and removes the script and the figures' temporaries.
TEST(Interrupt, MapEndsGnuplotAndRemovesItsScript) {
  TempDir tmp("interrupt-gnuplot");
  const std::string bin = tmp / "bin";
  fs::create_directories(bin);
  {
    std::ofstream g(bin + "/gnuplot");
    g << "#!/bin/sh\n# a gnuplot that hangs: it leaves a figure temporary and waits\n"
         ": > \"$(dirname \"$1\")/stand-in.svg.tmp\"\nexec sleep 60\n";
  }
  fs::permissions(bin + "/gnuplot", fs::perms::owner_all);
  const std::string out = tmp / "map";
  const pid_t pid = Spawn({"map", "--config", PaperConfigPath(), "--axis", "plant.lambda=0.5,1,2",
                           "--threads", "1", "--out", out},
                          tmp / "map.log", bin);
  std::vector<pid_t> drawing;
  ASSERT_TRUE(WaitFor(
      [&] {
        drawing = ChildrenOf(pid);
        return !drawing.empty() && !Temporaries(out).empty();
      },
      60))
      << testing::ReadText(tmp / "map.log");
  kill(pid, SIGTERM);
  EXPECT_EQ(WaitSignal(pid), SIGTERM);
  for (pid_t g : drawing)
    EXPECT_TRUE(WaitFor([&] { return kill(g, 0) != 0; }, 10)) << "gnuplot " << g << " runs on";
  // The script and the temporary the stand-in made next to it are registered and removed,
  // except what the stand-in made on its own (it is not a figure map asked for).
  std::vector<std::string> left;
  for (const auto& t : Temporaries(out))
    if (t.find("stand-in") == std::string::npos) left.push_back(t);
  EXPECT_TRUE(left.empty()) << First(left);
}

// nohup: an ignored SIGHUP stays ignored (the run goes on); SIGTERM still ends it cleanly.
TEST(Interrupt, IgnoredSignalsStayIgnored) {
  TempDir tmp("interrupt-nohup");
  const std::string out = tmp / "tune";
  signal(SIGHUP, SIG_IGN);
  const pid_t pid =
      Spawn({"tune", "--config", PaperConfigPath(), "--controller", "mrac", "--population", "16",
             "--max-generations", "30", "--threads", "1", "--out", out},
            tmp / "tune.log");
  signal(SIGHUP, SIG_DFL);
  ASSERT_TRUE(WaitFor([&] { return fs::exists(out + "/checkpoint.json"); }, 60));
  kill(pid, SIGHUP);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, WNOHANG), 0) << "SIGHUP ended a run started under nohup";
  kill(pid, SIGTERM);
  EXPECT_EQ(WaitSignal(pid), SIGTERM);
  EXPECT_TRUE(Temporaries(out).empty()) << First(Temporaries(out));
}

// kill -9 cannot be handled, but reproduce's stages die with it (parent-death signal), and a
// stage holds the directory's lock while it runs.
TEST(Interrupt, StagesDieWithReproduceEvenByKill9) {
  TempDir tmp("interrupt-kill9");
  const std::string out = tmp / "run";
  const pid_t pid = Spawn({"reproduce", "--config", PaperConfigPath(), "--profile", "quick",
                           "--threads", "1", "--out", out},
                          tmp / "log.txt");
  ASSERT_TRUE(WaitFor(
      [&] {
        return !ChildrenOf(pid).empty() &&
               fs::exists(out + ".incomplete/tune_mrac_seed1/history.csv");
      },
      60));
  const std::vector<pid_t> stages = ChildrenOf(pid);
  kill(pid, SIGKILL);
  EXPECT_EQ(WaitSignal(pid), SIGKILL);
  for (pid_t s : stages)
    EXPECT_TRUE(WaitFor([&] { return kill(s, 0) != 0; }, 10)) << "stage " << s << " runs on";
  EXPECT_TRUE(WaitFor([&] { return ProcessesUnder(out).empty(); }, 10))
      << First(ProcessesUnder(out));
  EXPECT_TRUE(Temporaries(out + ".incomplete").empty()) << First(Temporaries(out + ".incomplete"));
}

// The handler itself, deterministically: a process with a registered temporary and child, hit
// by SIGTERM, removes the one and ends the other.
TEST(Interrupt, HandlerRemovesRegisteredTemporariesAndEndsRegisteredChildren) {
  TempDir tmp("interrupt-handler");
  const std::string temp = tmp / "half.tmp";
  const std::string kept = tmp / "done.json";
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    InstallInterruptHandlers();
    std::ofstream(temp) << "half";
    std::ofstream(kept) << "{}";
    const ScopedTempFile guard(temp);
    const pid_t sleeper = fork();
    if (sleeper == 0) {
      execlp("sleep", "sleep", "100", static_cast<char*>(nullptr));
      _exit(127);
    }
    const ScopedChild child(sleeper);
    if (write(ready[1], &sleeper, sizeof sleeper) != sizeof sleeper) _exit(3);
    pause();
    _exit(4);  // not reached: the handler ends the process by the signal
  }
  close(ready[1]);
  pid_t sleeper = 0;
  ASSERT_EQ(read(ready[0], &sleeper, sizeof sleeper), static_cast<ssize_t>(sizeof sleeper));
  ASSERT_EQ(kill(sleeper, 0), 0) << "the child runs";
  kill(pid, SIGTERM);
  EXPECT_EQ(WaitSignal(pid), SIGTERM);
  EXPECT_FALSE(fs::exists(temp)) << "registered temporary left behind";
  EXPECT_TRUE(fs::exists(kept)) << "an unregistered (finished) file was removed";
  EXPECT_TRUE(WaitFor([&] { return kill(sleeper, 0) != 0; }, 5)) << "child still running";
}

TEST(OutputLock, ASecondWriterOfTheSameOutIsRefused) {
  TempDir tmp("lock");
  const std::string out = tmp / "tune";
  const pid_t first =
      Spawn({"tune", "--config", PaperConfigPath(), "--controller", "mrac", "--population", "16",
             "--max-generations", "30", "--threads", "1", "--out", out},
            tmp / "first.log");
  ASSERT_TRUE(WaitFor([&] { return fs::exists(out + "/checkpoint.json"); }, 60));
  const auto second = testing::RunArgv({"tune", "--config", PaperConfigPath(), "--controller",
                                        "mrac", "--population", "4", "--out", out});
  EXPECT_EQ(second.exit_code, 2) << second.output;
  EXPECT_NE(
      second.output.find("--out: " + out + " is being written by another adaptune process (pid " +
                         std::to_string(first) + ")"),
      std::string::npos)
      << second.output;
  EXPECT_NO_THROW(ReadJsonFile(out + "/checkpoint.json")) << "the first run's files are intact";
  // kill -9: the lock dies with its process, and the directory is free again.
  kill(first, SIGKILL);
  EXPECT_EQ(WaitSignal(first), SIGKILL);
  const auto third =
      testing::RunArgv({"tune", "--config", PaperConfigPath(), "--controller", "mrac",
                        "--population", "4", "--max-generations", "1", "--out", out});
  EXPECT_EQ(third.exit_code, 0) << third.output;
}

// reproduce creates or replaces only directories of its own, and respects their locks.
TEST(OutputLock, ReproduceReplacesOnlyItsOwnDirectories) {
  TempDir tmp("reproduce-dirs");
  const auto reproduce = [&](const std::string& out) {
    return testing::RunArgv({"reproduce", "--config", PaperConfigPath(), "--out", out}, tmp.str());
  };
  auto r = reproduce(".");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--out: \".\" cannot be replaced"), std::string::npos) << r.output;
  r = reproduce(tmp.str());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("is the working directory or contains it"), std::string::npos)
      << r.output;
  // A DIR.incomplete that reproduce did not make is never cleared.
  fs::create_directories(tmp / "thesis.incomplete/sub");
  std::ofstream(tmp / "thesis.incomplete/sub/thesis.tex") << "years of work";
  r = reproduce("thesis");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("not an adaptune reproduce directory"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(tmp / "thesis.incomplete/sub/thesis.tex"));
  // Nor a symbolic link's target.
  fs::create_directories(tmp / "target");
  std::ofstream(tmp / "target/keep.txt") << "keep";
  fs::create_directory_symlink(tmp / "target", tmp / "linked.incomplete");
  r = reproduce("linked");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("is a symbolic link"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(tmp / "target/keep.txt"));
  // An earlier reproduce output that another process holds (here: this test) is not replaced.
  fs::create_directories(tmp / "busy");
  std::ofstream(tmp / "busy/pipeline.json") << "{}";
  const std::string lock = tmp / "busy/.adaptune.lock";
  const int fd = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  r = reproduce("busy");
  close(fd);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("is being written by another adaptune process"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(tmp / "busy.incomplete"));
}

TEST(OutputLock, AFailedWriteRemovesItsTemporary) {
  TempDir tmp("write-fail");
  const std::string path = tmp / "big.json";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // A file-size limit stands in for a full disk: the write fails part-way (EFBIG).
    signal(SIGXFSZ, SIG_IGN);
    const rlimit lim{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &lim);
    try {
      WriteFileAtomic(path, std::string(1 << 20, 'x'));
    } catch (const std::runtime_error&) {
      _exit(fs::exists(path + ".tmp") ? 2 : fs::exists(path) ? 3 : 0);
    }
    _exit(1);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: no error; 2: the temporary was left; 3: renamed";
}

}  // namespace
}  // namespace adaptune
