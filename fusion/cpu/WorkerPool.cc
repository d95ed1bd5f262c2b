#include "fusion/cpu/WorkerPool.h"

#include <chrono>
#include <utility>

#include "core/Check.h"

namespace tessera::cpu {
namespace {

constexpr std::chrono::microseconds kSpin{200};

// Polls done() with a pause between tries until it holds (true) or kSpin passed.
template <typename Done>
bool Spin(Done done) {
  const auto until = std::chrono::steady_clock::now() + kSpin;
  for (int i = 0;; ++i) {
    if (done()) return true;
    if ((i & 63) == 63 && std::chrono::steady_clock::now() >= until) return false;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
}

}  // namespace

WorkerPool::WorkerPool(int threads) {
  for (int i = 1; i < threads; ++i) workers_.emplace_back([this] { loop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void WorkerPool::wake() {
  if (workers_.empty()) return;
  bool sleeping;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    sleeping = sleepers_ > 0;
    if (sleeping) ++rouse_;
  }
  if (sleeping) wake_.notify_all();
}

void WorkerPool::open(int64_t count, const Task& task) {
  TESSERA_CHECK(open_task_ == nullptr);
  open_task_ = &task;
  open_count_ = count;
  if (workers_.empty() || count <= 1) return;
  bool sleeping;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    count_ = count;
    next_.store(0, std::memory_order_relaxed);
    generation_.fetch_add(1, std::memory_order_release);
    sleeping = sleepers_ > 0;
  }
  if (sleeping) wake_.notify_all();
}

void WorkerPool::close() {
  TESSERA_CHECK(open_task_ != nullptr);
  const Task& task = *open_task_;
  const int64_t count = open_count_;
  open_task_ = nullptr;
  if (workers_.empty() || count <= 1) {
    for (int64_t i = 0; i < count; ++i) task(i);
    return;
  }
  drain(task, count);
  // Every task is taken: close the set (no worker joins it from now on) and wait for
  // those that joined to finish the tasks they took.
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = nullptr;
  }
  if (Spin([this] { return active_.load(std::memory_order_acquire) == 0; })) return;
  std::unique_lock<std::mutex> lock(mutex_);
  caller_waiting_ = true;
  done_.wait(lock, [this] { return active_.load(std::memory_order_relaxed) == 0; });
  caller_waiting_ = false;
}

void WorkerPool::TaskSet::wait() {
  if (pool_ != nullptr) std::exchange(pool_, nullptr)->close();
}

void WorkerPool::drain(const Task& task, int64_t count) {
  for (int64_t i; (i = next_.fetch_add(1, std::memory_order_relaxed)) < count;) task(i);
}

void WorkerPool::loop() {
  uint64_t seen = 0, roused = 0;
  for (;;) {
    const Task* task = nullptr;
    int64_t count = 0;
    Spin([&] { return generation_.load(std::memory_order_acquire) != seen; });
    {
      std::unique_lock<std::mutex> lock(mutex_);
      // Sleeps unless a set was opened since the last one; a rouse() ends the sleep
      // into another spin.
      ++sleepers_;
      wake_.wait(lock, [&] {
        return stop_ || generation_.load(std::memory_order_relaxed) != seen || rouse_ != roused;
      });
      --sleepers_;
      if (stop_) return;
      roused = rouse_;
      if (generation_.load(std::memory_order_relaxed) == seen) continue;  // roused: spin
      seen = generation_.load(std::memory_order_relaxed);
      if (task_ == nullptr) continue;  // that set is closed already
      task = task_;
      count = count_;
      active_.fetch_add(1, std::memory_order_relaxed);
    }
    drain(*task, count);
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_.fetch_sub(1, std::memory_order_acq_rel) == 1 && caller_waiting_) done_.notify_one();
  }
}

}  // namespace tessera::cpu
