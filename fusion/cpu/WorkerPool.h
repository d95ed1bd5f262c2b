#pragma once
// A fixed set of worker threads that run one indexed task set at a time with the
// caller. Tasks are handed out through an atomic counter, so a slow (preempted)
// thread does not hold the others up; and the caller waits only for workers that
// joined the task set, not for one that has not woken yet (on a loaded machine a
// worker can wait milliseconds for a core: the caller then does all the tasks itself).
//
// A warp is several short task sets in a row (copy, table, rows). Waking a sleeping
// thread through the kernel costs tens of microseconds on a virtual machine, per task
// set, which ate most of what the second thread saved. So a worker that finished a set
// spins (with a pause) for a short while before it sleeps, and the caller spins the
// same way for the workers that joined before it blocks; wake() at the start of a warp
// gets a sleeping worker spinning while the caller still does the serial part.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tessera::cpu {

class WorkerPool {
 public:
  using Task = std::function<void(int64_t)>;

  // Starts threads - 1 workers (the caller is the last thread).
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Rouses sleeping workers so that they spin for the task sets about to come.
  void wake();

  // Calls task(i) for every i in [0, count) and returns when all calls are done.
  void run(int64_t count, const Task& task) {
    open(count, task);
    close();
  }
  // The same in two halves, so that the caller can do other work while the workers
  // start on the set: open() hands the set out, close() has the caller take what is
  // left and returns when all calls are done. `task` must live until close(); every
  // open() is followed by close() (TaskSet below).
  void open(int64_t count, const Task& task);
  void close();

  // An open() that close()s when it goes out of scope, if nobody did before.
  class TaskSet {
   public:
    TaskSet(WorkerPool& pool, int64_t count, const Task& task) : pool_(&pool) { pool.open(count, task); }
    ~TaskSet() { wait(); }
    TaskSet(const TaskSet&) = delete;
    TaskSet& operator=(const TaskSet&) = delete;
    void wait();

   private:
    WorkerPool* pool_;
  };

 private:
  void drain(const Task& task, int64_t count);
  void loop();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::atomic<uint64_t> generation_{0};  // written under mutex_, polled without it
  uint64_t rouse_ = 0;                   // wake() calls that found a sleeper
  int sleepers_ = 0;                     // workers blocked on wake_
  bool stop_ = false;
  bool caller_waiting_ = false;          // the caller is blocked on done_
  std::atomic<int> active_{0};           // workers inside the open task set (changed under mutex_)
  const Task* task_ = nullptr;           // the open task set; null when closed
  int64_t count_ = 0;
  const Task* open_task_ = nullptr;      // the caller's side of open()/close()
  int64_t open_count_ = 0;
  std::atomic<int64_t> next_{0};
};

}  // namespace tessera::cpu
