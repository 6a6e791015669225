#include "mpdm/common/worker_pool.h"

#include <atomic>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace mpdm {
namespace {

TEST(WorkerPoolTest, RunsEveryIndexOnceOnEachOfManyLoops) {
  WorkerPool pool(3);
  for (int loop = 0; loop < 50; ++loop) {
    std::vector<std::atomic<int>> hits(200);
    const std::size_t n = pool.Run(
        hits.size(), [](std::size_t) { return true; }, [&](std::size_t i) { ++hits[i]; });
    EXPECT_EQ(n, hits.size());
    for (const auto& h : hits) ASSERT_EQ(h.load(), 1);
  }
}

TEST(WorkerPoolTest, StopsClaimingWhenRefusedAndRanAPrefix) {
  WorkerPool pool(2);
  std::vector<std::atomic<int>> hits(100);
  const std::size_t n = pool.Run(
      hits.size(), [](std::size_t i) { return i < 37; }, [&](std::size_t i) { ++hits[i]; });
  EXPECT_EQ(n, 37u);
  for (std::size_t i = 0; i < hits.size(); ++i) EXPECT_EQ(hits[i].load(), i < 37 ? 1 : 0) << i;
}

TEST(WorkerPoolTest, RethrowsATaskException) {
  WorkerPool pool(2);
  EXPECT_THROW(pool.Run(
                   10, [](std::size_t) { return true; },
                   [](std::size_t i) {
                     if (i == 4) throw std::runtime_error("task 4");
                   }),
               std::runtime_error);
  // The pool is usable afterwards.
  std::atomic<int> count{0};
  EXPECT_EQ(pool.Run(
                5, [](std::size_t) { return true; }, [&](std::size_t) { ++count; }),
            5u);
  EXPECT_EQ(count.load(), 5);
}

TEST(WorkerPoolTest, OneThreadRunsInline) {
  WorkerPool pool(1);
  std::vector<std::size_t> order;
  pool.Run(
      4, [](std::size_t) { return true; }, [&](std::size_t i) { order.push_back(i); });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3}));
}

}  // namespace
}  // namespace mpdm
