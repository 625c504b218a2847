#include "controllers/numerics/worker_pool.h"

#include <atomic>
#include <chrono>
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
  WorkerPool pool(2);
  std::atomic<int> inside{0}, most{0};
  auto task = [&](int) {
    const int now = inside.fetch_add(1) + 1;
    int seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {
    }
    // Hold the index long enough for another thread to pick up the next one.
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(20);
    while (std::chrono::steady_clock::now() < until) {
    }
    inside.fetch_sub(1);
  };
  pool.ForEach(3, task);
  EXPECT_GE(most.load(), 2);
}

}  // namespace
}  // namespace wmrlab
