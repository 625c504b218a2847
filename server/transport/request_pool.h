#pragma once
// A small fixed pool of threads for the request handlers that are too heavy for an I/O thread
// (reading a whole series from the store, building a scenario, comparing runs): while they run,
// the I/O threads keep answering /api/health, the dashboard's page and the live viewers.
//
// Bounded on purpose: `threads` workers and at most `queue_limit` requests waiting. TryPost
// refuses beyond that (the session answers 503 `busy` with Retry-After), so a client that
// fires thousands of exports queues none of them in memory. Post is for continuations of work
// already admitted (the next piece of a streamed body): it is never refused, and its count is
// bounded by the connections that stream.

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace wmrlab {

class RequestPool {
 public:
  RequestPool(int threads, std::size_t queue_limit);
  // Stops: jobs not yet started are dropped (their owners see their sessions closed).
  ~RequestPool();
  RequestPool(const RequestPool&) = delete;
  RequestPool& operator=(const RequestPool&) = delete;

  // False when `queue_limit` new requests already wait, or the pool is stopping.
  bool TryPost(std::function<void()> job);
  // Always queued (unless stopping): for the continuation of an admitted request.
  void Post(std::function<void()> job);
  // Ends the workers after the jobs they are running; idempotent.
  void Stop();

  std::size_t queued() const;
  std::size_t queue_limit() const { return queue_limit_; }

 private:
  struct Job {
    std::function<void()> work;
    bool admitted_new;  // counted against queue_limit_
  };
  void Work();

  const std::size_t queue_limit_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> jobs_;
  std::size_t new_waiting_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace wmrlab
