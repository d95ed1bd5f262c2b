#pragma once
// A child process of `tessera demo` or `tessera bench fusion`: started with
// fork+exec, told to stop with SIGTERM, killed if it does not. PR_SET_PDEATHSIG makes
// it end with its parent even if the parent is killed with SIGKILL.
#include <string>
#include <sys/types.h>
#include <vector>

#include "core/Expected.h"

namespace tessera {

enum class ChildStdout { kInherit, kPipe };

// The environment a child starts with: `env` (an environ-style array, null-terminated)
// with glibc's tunable glibc.malloc.hugetlb=1 added to GLIBC_TUNABLES, unless a
// hugetlb setting is there already or TESSERA_HUGE_PAGES=0. With it malloc asks for
// transparent huge pages (madvise) for its heap and large blocks: polar models and the
// rolling grid are megabytes each, and first touches of 4 KB pages made fusion's
// start with many new sensors its slowest time (figures in docs/fusion.md, "Huge
// pages"). glibc before 2.35 ignores the tunable.
std::vector<std::string> ChildEnvironment(const char* const* env);

class ChildProcess {
 public:
  static Expected<ChildProcess> Spawn(const std::string& name, const std::vector<std::string>& argv, ChildStdout out);
  ChildProcess(ChildProcess&& o) noexcept;
  ChildProcess& operator=(ChildProcess&&) = delete;
  ~ChildProcess();  // stops the child if still running

  const std::string& name() const { return name_; }
  pid_t pid() const { return pid_; }
  int stdoutFd() const { return stdout_fd_; }
  // Non-blocking: true once the child has exited; exit status in exitStatus().
  bool poll();
  // Sends SIGTERM (no wait), so several children can stop in parallel.
  void terminate();
  // Waits up to grace_s for the exit, then SIGKILL. Returns the exit status (128+sig if killed).
  int waitOrKill(double grace_s);
  int stop(double grace_s) {
    terminate();
    return waitOrKill(grace_s);
  }
  int exitStatus() const { return exit_status_; }

 private:
  ChildProcess(std::string name, pid_t pid, int fd) : name_(std::move(name)), pid_(pid), stdout_fd_(fd) {}
  std::string name_;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  bool exited_ = false;
  int exit_status_ = -1;
};

}  // namespace tessera
