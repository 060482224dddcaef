#include "adaptune/report/interrupt.h"

#include <pthread.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace adaptune {
namespace {

// Fixed tables, read by the handler. A temporary path is a malloc'ed copy owned by its slot.
constexpr int kTempSlots = 512;
constexpr int kChildSlots = 64;
std::atomic<char*> g_temps[kTempSlots];
std::atomic<pid_t> g_children[kChildSlots];
std::atomic<bool> g_installed{false};
// Set by the handler before it reads a slot: from then on a slot's path is never freed (the
// handler may be using it), only leaked, since the process is about to end.
std::atomic<bool> g_dying{false};
// Children being started and not yet registered (SpawnGuard).
std::atomic<int> g_spawning{0};

void SleepMs(long ms) {
  timespec ts{0, ms * 1000000L};
  while (nanosleep(&ts, &ts) < 0 && errno == EINTR) {
  }
}

// Waits for `pid` up to `ms`; true if it was reaped (or is not our child any more).
bool WaitUpTo(pid_t pid, long ms) {
  for (long t = 0;; t += 5) {
    const pid_t w = waitpid(pid, nullptr, WNOHANG);
    if (w == pid || (w < 0 && errno != EINTR)) return true;
    if (t >= ms) return false;
    SleepMs(5);
  }
}

constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP};

static_assert(std::atomic<char*>::is_always_lock_free && std::atomic<pid_t>::is_always_lock_free,
              "the handler needs lock-free atomics");

void OnInterrupt(int sig) {
  const int saved = errno;
  g_dying.store(true);
  // A child being started on another thread is registered within moments.
  for (int t = 0; t < 1000 && g_spawning.load() > 0; ++t) SleepMs(1);
  // The children first (an adaptune child removes its own temporaries on SIGTERM), then ours.
  for (auto& c : g_children) {
    const pid_t pid = c.load();
    if (pid > 0) kill(pid, SIGTERM);
  }
  for (auto& c : g_children) {
    const pid_t pid = c.load();
    if (pid <= 0) continue;
    if (!WaitUpTo(pid, 5000)) {
      kill(pid, SIGKILL);
      WaitUpTo(pid, 1000);
    }
  }
  for (auto& t : g_temps) {
    char* p = t.load();
    if (p) unlink(p);
  }
  // End by the same signal, with its default action.
  signal(sig, SIG_DFL);
  errno = saved;
  raise(sig);
}

}  // namespace

void InstallInterruptHandlers() {
  if (g_installed.exchange(true)) return;
  struct sigaction sa;
  std::memset(&sa, 0, sizeof sa);
  sa.sa_handler = OnInterrupt;
  sigemptyset(&sa.sa_mask);
  // Block the others while one is handled: one cleanup, whichever arrives first.
  for (int s : kSignals) sigaddset(&sa.sa_mask, s);
  for (int s : kSignals) {
    struct sigaction old;
    // An ignored signal stays ignored (nohup, background jobs).
    if (sigaction(s, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(s, &sa, nullptr);
  }
}

SpawnGuard::SpawnGuard() {
  g_spawning.fetch_add(1);
  sigset_t block;
  sigemptyset(&block);
  for (int s : kSignals) sigaddset(&block, s);
  pthread_sigmask(SIG_BLOCK, &block, &old_);
}

SpawnGuard::~SpawnGuard() {
  // Registered by now: the handler may proceed (and run here once the signals are unblocked).
  g_spawning.fetch_sub(1);
  pthread_sigmask(SIG_SETMASK, &old_, nullptr);
}

pid_t WaitChild(pid_t pid, int* status) {
  pid_t w;
  while ((w = waitpid(pid, status, 0)) < 0 && errno == EINTR) {
  }
  return w;
}

ScopedTempFile::ScopedTempFile(const std::string& path) {
  char* copy = strdup(path.c_str());
  if (!copy) throw std::bad_alloc();
  for (int i = 0; i < kTempSlots; ++i) {
    char* expected = nullptr;
    if (g_temps[i].compare_exchange_strong(expected, copy)) {
      slot_ = i;
      return;
    }
  }
  std::free(copy);
  throw std::runtime_error("more than 512 temporary files at once: " + path);
}

ScopedTempFile::~ScopedTempFile() {
  if (slot_ < 0) return;
  // The handler may read the slot at any moment: empty it first, then free it unless the
  // handler has started (it may hold the pointer; the process is ending anyway).
  char* p = g_temps[slot_].exchange(nullptr);
  if (!g_dying.load()) std::free(p);
}

ScopedChild::ScopedChild(pid_t pid) {
  for (int i = 0; i < kChildSlots; ++i) {
    pid_t expected = 0;
    if (g_children[i].compare_exchange_strong(expected, pid)) {
      slot_ = i;
      return;
    }
  }
  throw std::runtime_error("more than 64 child processes at once");
}

ScopedChild::~ScopedChild() {
  if (slot_ >= 0) g_children[slot_].store(0);
}

}  // namespace adaptune
