#pragma once
// Helpers for the multi-process tests: child processes with their output in files
// (stopped politely or SIGKILLed), the port a gateway listens on,
// and a minimal HTTP/1.0 GET over loopback.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace tessera {
namespace fs = std::filesystem;

// A child process with stdout and stderr in files; SIGTERM then SIGKILL on scope exit,
// or SIGKILL at once with kill9() (a crash: no handler runs, nothing is saved).
class Proc {
 public:
  Proc(const std::string& name, std::vector<std::string> args, const fs::path& dir)
      : out_(dir / (name + ".out")), err_(dir / (name + ".err")) {
    args.insert(args.begin(), TESSERA_BIN);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    EXPECT_EQ(posix_spawn(&pid_, TESSERA_BIN, &fa, nullptr, argv.data(), environ), 0) << name;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Proc() { stop(); }
  bool running() {
    if (exited_) return false;
    int st = 0;
    if (waitpid(pid_, &st, WNOHANG) == pid_) {
      exited_ = true;
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    return !exited_;
  }
  int waitExit(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (running() && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return running() ? -1 : status_;
  }
  // SIGKILL, then waits until it is reaped; the exit status is then 128 + 9.
  int kill9() {
    if (running()) kill(pid_, SIGKILL);
    return waitExit(10.0);
  }
  int stop() {
    if (!running()) return status_;
    kill(pid_, SIGTERM);
    if (waitExit(10.0) >= 0) return status_;
    kill(pid_, SIGKILL);
    return waitExit(5.0);
  }
  std::string out() const { return Slurp(out_); }
  std::string err() const { return Slurp(err_); }
  pid_t pid() const { return pid_; }
  // A file's contents ("" when it cannot be read): also a finished process's logs.
  static std::string Slurp(const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  }

 private:
  fs::path out_, err_;
  pid_t pid_ = -1;
  bool exited_ = false;
  int status_ = -1;
};

// The end of every process log (NAME.out, NAME.err) in dir, for a failed test: a
// process's stderr and its stdout, where Fast DDS writes its own errors (a refused
// handshake, a transport that failed to start).
inline void PrintLogTails(const fs::path& dir, size_t tail_bytes = 4096) {
  std::vector<fs::path> logs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".out" || e.path().extension() == ".err") logs.push_back(e.path());
  std::sort(logs.begin(), logs.end());
  for (const auto& p : logs) {
    const std::string text = Proc::Slurp(p);
    if (text.empty()) continue;
    const bool cut = text.size() > tail_bytes;
    std::printf("---- %s (%s%zu bytes) ----\n%s\n", p.filename().c_str(), cut ? "the end of " : "", text.size(),
                text.substr(cut ? text.size() - tail_bytes : 0).c_str());
  }
}

struct HttpReply {
  int status = 0;
  std::string body;
};

inline HttpReply HttpGet(int port, const std::string& path) {
  HttpReply r;
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    close(fd);
    return r;
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  (void)!write(fd, req.data(), req.size());
  std::string all;
  char buf[65536];
  ssize_t n;
  while ((n = read(fd, buf, sizeof buf)) > 0) all.append(buf, static_cast<size_t>(n));
  close(fd);
  const size_t sp = all.find(' '), hdr_end = all.find("\r\n\r\n");
  if (sp == std::string::npos || hdr_end == std::string::npos) return r;
  r.status = std::atoi(all.c_str() + sp + 1);
  r.body = all.substr(hdr_end + 4);
  return r;
}

// The port of a `tessera gateway --port 0`: it prints its URL
// (http://127.0.0.1:PORT/) as the first line of stdout once it listens. 0 when that
// does not happen within timeout_s (or the gateway exits first).
inline int GatewayPort(Proc& gateway, double timeout_s = 30.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  const std::string prefix = "http://127.0.0.1:";
  for (;;) {
    const std::string o = gateway.out();
    const size_t eol = o.find('\n');
    if (o.rfind(prefix, 0) == 0 && eol != std::string::npos) return std::atoi(o.c_str() + prefix.size());
    if (!gateway.running() || std::chrono::steady_clock::now() >= end) return 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}


}  // namespace tessera
