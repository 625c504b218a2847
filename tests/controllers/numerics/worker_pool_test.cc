#include "controllers/numerics/worker_pool.h"

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace wmrlab {
namespace {

TEST(WorkerPool, RunsEveryIndexOnceOnEveryCall) {
  for (int workers : {0, 1, 3}) {
    WorkerPool pool(workers);
    EXPECT_EQ(pool.workers(), workers);
    std::vector<std::atomic<int>> runs(7);
    auto task = [&](int index) { runs[static_cast<std::size_t>(index)].fetch_add(1); };
    // The same threads serve many calls (no thread per call), each call complete on return.
    for (int call = 1; call <= 200; ++call) {
      pool.ForEach(7, task);
      for (const auto& count : runs) ASSERT_EQ(count.load(), call) << workers << " workers";
    }
    int none = 0;
    auto never = [&](int) { ++none; };
    pool.ForEach(0, never);
    EXPECT_EQ(none, 0);
  }
}

TEST(WorkerPool, SpreadsWorkOverItsThreads) {
  // Each index waits until two indices have been inside at once: a pool that ran its indices one
  // after another would never get there. No clock decides the outcome; the deadline only keeps a
  // broken pool from hanging the suite.
  WorkerPool pool(2);
  std::atomic<int> inside{0};
  std::atomic<bool> met{false};
  std::mutex threads_mutex;
  std::set<std::thread::id> threads;
  auto task = [&](int) {
    {
      const std::lock_guard<std::mutex> lock(threads_mutex);
      threads.insert(std::this_thread::get_id());
    }
    if (inside.fetch_add(1) + 1 >= 2) met = true;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!met.load() && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
    inside.fetch_sub(1);
  };
  pool.ForEach(3, task);
  EXPECT_TRUE(met.load());
  EXPECT_GE(threads.size(), 2u);
}

}  // namespace
}  // namespace wmrlab
