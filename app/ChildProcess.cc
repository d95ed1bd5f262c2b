#include "app/ChildProcess.h"

#include <chrono>
#include <csignal>
#include <cstring>
#include <string_view>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

extern char** environ;

namespace tessera {

std::vector<std::string> ChildEnvironment(const char* const* env) {
  constexpr std::string_view kTunables = "GLIBC_TUNABLES=", kHugeTlb = "glibc.malloc.hugetlb";
  std::vector<std::string> out;
  bool wanted = true, tunables_seen = false;
  for (const char* const* e = env; e != nullptr && *e != nullptr; ++e) {
    out.emplace_back(*e);
    if (std::string_view(*e) == "TESSERA_HUGE_PAGES=0") wanted = false;
  }
  for (std::string& e : out) {
    if (std::string_view(e).substr(0, kTunables.size()) != kTunables) continue;
    tunables_seen = true;
    if (wanted && e.find(kHugeTlb) == std::string::npos)
      e += (e.size() > kTunables.size() ? ":" : "") + std::string(kHugeTlb) + "=1";
  }
  if (wanted && !tunables_seen) out.push_back(std::string(kTunables) + std::string(kHugeTlb) + "=1");
  return out;
}

Expected<ChildProcess> ChildProcess::Spawn(const std::string& name, const std::vector<std::string>& argv,
                                           ChildStdout out) {
  // Everything the child needs is prepared before fork: after it only
  // async-signal-safe calls are allowed (this process has threads).
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const std::vector<std::string> env = ChildEnvironment(environ);
  std::vector<char*> envp;
  for (const auto& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  int fds[2] = {-1, -1};
  if (out == ChildStdout::kPipe && pipe(fds) != 0)
    return MakeError(ErrorKind::kEnvironment, "pipe: " + std::string(std::strerror(errno)));
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return MakeError(ErrorKind::kEnvironment, "fork: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);  // the parent died before prctl took effect
    // The parent blocks SIGINT/SIGTERM for its watcher thread; the child's own
    // ShutdownSignal sets its mask again, but start from a clean one.
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    if (out == ChildStdout::kPipe) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      close(fds[1]);
    }
    execve("/proc/self/exe", args.data(), envp.data());
    _exit(127);
  }
  if (out == ChildStdout::kPipe) close(fds[1]);
  return ChildProcess(name, pid, out == ChildStdout::kPipe ? fds[0] : -1);
}

ChildProcess::ChildProcess(ChildProcess&& o) noexcept
    : name_(std::move(o.name_)), pid_(o.pid_), stdout_fd_(o.stdout_fd_), exited_(o.exited_), exit_status_(o.exit_status_) {
  o.pid_ = -1;
  o.stdout_fd_ = -1;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !exited_) stop(2.0);
  if (stdout_fd_ >= 0) close(stdout_fd_);
}

bool ChildProcess::poll() {
  if (exited_ || pid_ <= 0) return true;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    exit_status_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  return exited_;
}

void ChildProcess::terminate() {
  if (!poll()) kill(pid_, SIGTERM);
}

int ChildProcess::waitOrKill(double grace_s) {
  if (poll()) return exit_status_;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(grace_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (poll()) return exit_status_;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid_, SIGKILL);
  int status = 0;
  waitpid(pid_, &status, 0);
  exited_ = true;
  exit_status_ = 128 + SIGKILL;
  return exit_status_;
}

}  // namespace tessera
