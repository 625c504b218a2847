#pragma once
// A small persistent pool of worker threads for per-tick parallel work (formation-dmpc solves
// one MPC per robot each tick). Threads are created once in the constructor, never per tick;
// ForEach(count, task) runs task(0) … task(count − 1), the calling thread taking part, and
// returns when all are done. Results are deterministic as long as task(i) writes only what
// belongs to i: which thread runs which index does not matter. ForEach does not allocate.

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

  int workers() const { return static_cast<int>(threads_.size()); }

  template <typename Task>
  void ForEach(int count, Task& task) {
    Run(count, [](void* context, int index) { (*static_cast<Task*>(context))(index); }, &task);
  }

 private:
  using TaskFunction = void (*)(void*, int);
  void Run(int count, TaskFunction function, void* context);
  void WorkerLoop();
  void Drain();  // claims and runs indices until none is left

  std::vector<std::thread> threads_;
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
