#include "controllers/numerics/worker_pool.h"

namespace wmrlab {

WorkerPool::WorkerPool(int workers) : workers_(workers > 0 ? workers : 0) {}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  work_ready_.notify_all();
  for (auto& thread : threads_) thread.join();
}

void WorkerPool::Drain() {
  for (int index = next_.fetch_add(1, std::memory_order_relaxed); index < count_;
       index = next_.fetch_add(1, std::memory_order_relaxed))
    function_(context_, index);
}

void WorkerPool::Run(int count, TaskFunction function, void* context) {
  if (count <= 0) return;
  if (workers_ == 0 || count == 1) {
    for (int index = 0; index < count; ++index) function(context, index);
    return;
  }
  // Only the thread calling ForEach touches threads_ (and the destructor, after it).
  if (threads_.empty())
    for (int i = 0; i < workers_; ++i) threads_.emplace_back([this] { WorkerLoop(); });
  {
    std::lock_guard<std::mutex> lock(mutex_);
    function_ = function;
    context_ = context;
    count_ = count;
    next_.store(0, std::memory_order_relaxed);
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  work_ready_.notify_all();
  Drain();
  // Every worker must have left this generation before the task's context may go away.
  std::unique_lock<std::mutex> lock(mutex_);
  work_done_.wait(lock, [this] { return busy_ == 0; });
}

void WorkerPool::WorkerLoop() {
  std::uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_ready_.wait(lock, [&] { return stopping_ || generation_ != seen; });
      if (stopping_) return;
      seen = generation_;
    }
    Drain();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --busy_;
    }
    work_done_.notify_one();
  }
}

}  // namespace wmrlab
