#include "report/interrupt.h"

#include <signal.h>
#include <sys/wait.h>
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

static_assert(std::atomic<char*>::is_always_lock_free && std::atomic<pid_t>::is_always_lock_free,
              "the handler needs lock-free atomics");

void OnInterrupt(int sig) {
  const int saved = errno;
  // The children first (an adaptune child removes its own temporaries on SIGTERM), then ours.
  for (auto& c : g_children) {
    const pid_t pid = c.load();
    if (pid > 0) kill(pid, SIGTERM);
  }
  for (auto& c : g_children) {
    const pid_t pid = c.load();
    if (pid <= 0) continue;
    while (waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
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
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&sa.sa_mask, s);
  for (int s : {SIGINT, SIGTERM, SIGHUP}) sigaction(s, &sa, nullptr);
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
  // The handler may read the slot at any moment: empty it first, then free.
  char* p = g_temps[slot_].exchange(nullptr);
  std::free(p);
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
