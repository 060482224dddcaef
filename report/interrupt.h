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
#include <sys/types.h>

#include <string>

namespace adaptune {

/// Installs the handler (idempotent). A child process started by fork + exec gets the default
/// dispositions back at exec; the adaptune children install their own.
void InstallInterruptHandlers();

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

/// Registers the child `pid` to end (SIGTERM, then wait) on an interrupt, until destroyed. The
/// owner waits for the child itself before destroying this.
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
