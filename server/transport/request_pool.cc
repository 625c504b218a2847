#include "server/transport/request_pool.h"

#include <algorithm>
#include <cstdio>
#include <exception>

namespace wmrlab {

RequestPool::RequestPool(int threads, std::size_t queue_limit) : queue_limit_(queue_limit) {
  for (int i = 0; i < std::max(threads, 1); ++i) threads_.emplace_back([this] { Work(); });
}

RequestPool::~RequestPool() { Stop(); }

bool RequestPool::TryPost(std::function<void()> job) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || new_waiting_ >= queue_limit_) return false;
    ++new_waiting_;
    jobs_.push_back({std::move(job), true});
  }
  wake_.notify_one();
  return true;
}

void RequestPool::Post(std::function<void()> job) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    jobs_.push_back({std::move(job), false});
  }
  wake_.notify_one();
}

void RequestPool::Stop() {
  std::deque<Job> dropped;
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
    dropped.swap(jobs_);
    new_waiting_ = 0;
  }
  wake_.notify_all();
  for (auto& thread : threads_)
    if (thread.joinable()) thread.join();
  threads_.clear();
  // `dropped` goes out of scope here, outside the lock: its jobs own sessions whose destructors
  // may take other locks.
}

std::size_t RequestPool::queued() const {
  std::lock_guard lock(mutex_);
  return jobs_.size();
}

void RequestPool::Work() {
  while (true) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
      if (job.admitted_new) --new_waiting_;
    }
    try {
      job.work();
    } catch (const std::exception& e) {
      // Jobs answer their own errors; this is a last guard so that a worker never dies.
      std::fprintf(stderr, "wmrlab request pool: a job failed: %s\n", e.what());
    }
  }
}

}  // namespace wmrlab
