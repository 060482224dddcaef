// Interrupted runs and shared output directories (issue 19, items 4 and 5): SIGTERM or SIGINT to
// reproduce, map or tune ends their children and leaves no temporary file; reproduce leaves a
// directory named DIR.incomplete, never a DIR that looks finished; a second writer of the same
// --out is refused; a failed write removes its temporary.
#include "report/interrupt.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "report/output.h"
#include "tests/test_util.h"

extern char** environ;

namespace adaptune {
namespace {

namespace fs = std::filesystem;
using testing::PaperConfigPath;
using testing::TempDir;

pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> all{ADAPTUNE_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ), 0);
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
    EXPECT_TRUE(ProcessesUnder(out).empty()) << ProcessesUnder(out).front();
    EXPECT_TRUE(Temporaries(out + ".incomplete").empty()) << Temporaries(out + ".incomplete")[0];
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
    EXPECT_TRUE(ProcessesUnder(c.out).empty()) << ProcessesUnder(c.out).front();
    EXPECT_TRUE(Temporaries(c.out).empty()) << Temporaries(c.out)[0];
  }
  // The interrupted tuning's checkpoint is whole (written to a temporary and renamed).
  EXPECT_NO_THROW(ReadJsonFile(tune_out + "/checkpoint.json"));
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
