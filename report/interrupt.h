#pragma once
// What an interrupted adaptune leaves behind: nothing running and no temporary file. The program
// installs one handler for SIGINT, SIGTERM and SIGHUP (InstallInterruptHandlers, from main);
// while a temporary file or a child process is registered here, the handler removes the file,
// sends the child SIGTERM and waits for it, then ends the process by the same signal (so the
// caller sees "killed by SIGTERM", exit status 128 + signal in a shell).
//
// The registry is a fixed table of atomics that the handler reads without locks or allocation
// (async-signal-safe); registration is RAII and thread-safe. SIGKILL cannot be handled: a
// `kill -9` leaves at most the temporary files of the moment (never a renamed, half-written
// result) and orphans its children, which finish on their own.
#include <signal.h>
#include <sys/types.h>

#include <string>

namespace adaptune {

/// Installs the handler (idempotent) for each of the three signals that the process does not
/// ignore: under `nohup` (SIGHUP ignored) or as a background job of a non-interactive shell
/// (SIGINT ignored) those stay ignored. A child process started by fork + exec gets the default
/// dispositions back at exec (ignored ones stay ignored); the adaptune children install their
/// own.
void InstallInterruptHandlers();

/// Held while a child process is started and registered (ScopedChild): the three signals are
/// blocked in the calling thread, and a handler that runs meanwhile on another thread (a TBB
/// worker) waits up to 1 s for the registration, so no child escapes the cleanup. The child
/// must get `child_mask()` (the caller's mask before blocking) back before it runs.
class SpawnGuard {
 public:
  SpawnGuard();
  ~SpawnGuard();
  SpawnGuard(const SpawnGuard&) = delete;
  SpawnGuard& operator=(const SpawnGuard&) = delete;
  const sigset_t& child_mask() const { return old_; }

 private:
  sigset_t old_;
};

/// Registers `path` as a temporary file to remove on an interrupt, until destroyed.
class ScopedTempFile {
 public:
  explicit ScopedTempFile(const std::string& path);
  ~ScopedTempFile();
  ScopedTempFile(const ScopedTempFile&) = delete;
  ScopedTempFile& operator=(const ScopedTempFile&) = delete;

 private:
  int slot_ = -1;
};

/// waitpid(pid, status, 0), retried after a signal: `pid` once reaped, else -1 (errno set).
pid_t WaitChild(pid_t pid, int* status);

/// Registers the child `pid` to end on an interrupt (SIGTERM, then up to 5 s for it to exit,
/// then SIGKILL), until destroyed. The owner destroys it right after reaping the child, so that
/// a reused pid is never signalled.
class ScopedChild {
 public:
  explicit ScopedChild(pid_t pid);
  ~ScopedChild();
  ScopedChild(const ScopedChild&) = delete;
  ScopedChild& operator=(const ScopedChild&) = delete;

 private:
  int slot_ = -1;
};

}  // namespace adaptune
