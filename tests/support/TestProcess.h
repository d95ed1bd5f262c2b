#pragma once
// A child process of a test (`tessera`, `fastdds`): its stdout and stderr go to
// NAME.out and NAME.err in a log folder, and it is stopped (SIGTERM, then SIGKILL)
// and reaped when it goes out of scope, so that no assertion that ends a test early
// leaves a process behind. kill9() is the crash: SIGKILL at once, no handler runs.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace tessera {
namespace fs = std::filesystem;

// A file's contents ("" when it cannot be read): also a finished process's logs.
inline std::string ReadFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Prints the end of a log file under a header naming it; nothing for an empty one.
inline void PrintLogTail(const fs::path& p, size_t tail_bytes = 4096) {
  const std::string text = ReadFile(p);
  if (text.empty()) return;
  const bool cut = text.size() > tail_bytes;
  std::printf("---- %s (%s%zu bytes) ----\n%s\n", p.filename().c_str(), cut ? "the end of " : "", text.size(),
              text.substr(cut ? text.size() - tail_bytes : 0).c_str());
}

// The end of every process log (NAME.out, NAME.err) in dir, for a failed test: a
// process's stderr and its stdout, where Fast DDS writes its own errors (a refused
// handshake, a transport that failed to start).
inline void PrintLogTails(const fs::path& dir, size_t tail_bytes = 4096) {
  std::vector<fs::path> logs;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".out" || e.path().extension() == ".err") logs.push_back(e.path());
  std::sort(logs.begin(), logs.end());
  for (const auto& p : logs) PrintLogTail(p, tail_bytes);
}

struct TestProcessOptions {
  // In a process group of its own, signalled as a whole: for a program that starts
  // children of its own (the `fastdds` script leaves its server running when only the
  // script is killed).
  bool own_process_group = false;
};

class TestProcess {
 public:
  using Options = TestProcessOptions;

  // Starts `program` (a path, or a name looked up in PATH) with `args`; argv[0] is
  // `program`. A start that fails fails the test.
  TestProcess(const std::string& name, const std::string& program, std::vector<std::string> args,
              const fs::path& log_dir, Options options = {})
      : out_(log_dir / (name + ".out")), err_(log_dir / (name + ".err")), group_(options.own_process_group) {
    args.insert(args.begin(), program);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    if (group_) {
      posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
      posix_spawnattr_setpgroup(&attr, 0);
    }
    const int rc = posix_spawnp(&pid_, program.c_str(), &fa, &attr, argv.data(), environ);
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) {
      pid_ = -1;
      exited_ = true;
      ADD_FAILURE() << "cannot start " << name << " (" << program << "): " << std::strerror(rc);
    }
  }
  ~TestProcess() {
    if (stop() < 0 && pid_ > 0) waitpid(pid_, nullptr, 0);  // SIGKILLed: reaped whatever it takes
  }
  TestProcess(const TestProcess&) = delete;
  TestProcess& operator=(const TestProcess&) = delete;

  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  bool running() {
    if (exited_) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      exited_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      if (group_) ::kill(-pid_, SIGKILL);  // what the leader left running in its group
    }
    return !exited_;
  }
  // The exit status (128 + N for signal N), or -1 while it still runs after timeout_s.
  int waitExit(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return running() ? -1 : status_;
  }
  // SIGKILL, then waits until it is reaped; the exit status is then 128 + 9.
  int kill9() {
    if (running()) send(SIGKILL);
    return waitExit(10.0);
  }
  // SIGTERM (a clean shutdown), SIGKILL when that takes over 10 s; the exit status.
  int stop() {
    if (!running()) return status_;
    send(SIGTERM);
    if (waitExit(10.0) >= 0) return status_;
    send(SIGKILL);
    return waitExit(5.0);
  }
  std::string out() const { return ReadFile(out_); }
  std::string err() const { return ReadFile(err_); }
  // Its stderr's and stdout's ends, for a failure's output.
  void printLogTails(size_t tail_bytes = 4096) const {
    PrintLogTail(err_, tail_bytes);
    PrintLogTail(out_, tail_bytes);
  }

 private:
  void send(int sig) const { ::kill(group_ ? -pid_ : pid_, sig); }

  fs::path out_, err_;
  bool group_ = false;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

}  // namespace tessera
