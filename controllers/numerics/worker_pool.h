#pragma once
// A small persistent pool of worker threads for per-tick parallel work (formation-dmpc solves
// one MPC per robot each tick). Threads are created once in the constructor, never per tick;
// ForEach(count, task) runs task(0) … task(count − 1), the calling thread taking part, and
// returns when all are done. Results are deterministic as long as task(i) writes only what
// belongs to i: which thread runs which index does not matter. ForEach does not allocate
// after its first call.
//
// The threads start at the first ForEach, on the thread that runs the work, not in the
// constructor: a controller built while a run is prepared (on an HTTP request thread, and
// while the run waits in the queue) holds no threads until its run starts.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace wmrlab {

class WorkerPool {
 public:
  // `workers` extra threads (0: ForEach runs everything on the caller).
  explicit WorkerPool(int workers);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int workers() const { return workers_; }

  template <typename Task>
  void ForEach(int count, Task& task) {
    Run(count, [](void* context, int index) { (*static_cast<Task*>(context))(index); }, &task);
  }

 private:
  using TaskFunction = void (*)(void*, int);
  void Run(int count, TaskFunction function, void* context);
  void WorkerLoop();
  void Drain();  // claims and runs indices until none is left

  int workers_ = 0;
  std::vector<std::thread> threads_;  // started by the first Run with work to share
  std::mutex mutex_;
  std::condition_variable work_ready_, work_done_;
  std::uint64_t generation_ = 0;  // bumped per ForEach; workers wake on a new one
  bool stopping_ = false;
  int busy_ = 0;                  // workers still inside the current generation
  TaskFunction function_ = nullptr;
  void* context_ = nullptr;
  int count_ = 0;
  std::atomic<int> next_{0};
};

}  // namespace wmrlab
