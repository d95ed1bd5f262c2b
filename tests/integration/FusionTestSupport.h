#pragma once
// Helpers for the fusion integration tests: a child `tessera` process that can be
// SIGKILLed (this one predates kill9() on IntegrationSupport.h's Proc), and waiting for
// a condition on DDS samples.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace tessera {

class FusionChild {
 public:
  FusionChild(const std::string& name, std::vector<std::string> args, const std::filesystem::path& dir)
      : err_(dir / (name + ".err")) {
    args.insert(args.begin(), TESSERA_BIN);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    const std::string out = (dir / (name + ".out")).string();
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (posix_spawn(&pid_, TESSERA_BIN, &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~FusionChild() { stop(); }
  FusionChild(const FusionChild&) = delete;
  FusionChild& operator=(const FusionChild&) = delete;

  bool started() const { return pid_ > 0; }
  bool running() {
    if (pid_ <= 0 || exited_) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      exited_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return !exited_;
  }
  void kill9() {
    if (running()) ::kill(pid_, SIGKILL);
    wait(5.0);
  }
  int stop() {
    if (!running()) return status_;
    ::kill(pid_, SIGTERM);
    if (wait(10.0) >= 0) return status_;
    ::kill(pid_, SIGKILL);
    return wait(5.0);
  }
  int wait(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return running() ? -1 : status_;
  }
  std::string err() const {
    std::ifstream f(err_);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }

 private:
  std::filesystem::path err_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

// Polls `done` every 20 ms until it returns true or timeout_s passes.
inline bool WaitUntil(double timeout_s, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

inline double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace tessera
