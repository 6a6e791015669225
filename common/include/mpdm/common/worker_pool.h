#pragma once
// A fixed set of worker threads that run one indexed loop at a time (the calling thread joins
// in). Kept alive across calls: the planner runs its rollouts on one every cycle, and training
// its replicas every step, where starting threads each time would cost more than small scenes'
// rollouts or short steps.

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace mpdm {

class WorkerPool {
 public:
  // `threads` >= 1 counts the calling thread: 1 runs everything inline.
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Calls task(i) for i = 0, 1, ... in claiming order until `n` or until claim(i) returns false
  // (checked before each claim; once false, no further index is claimed). Returns the number of
  // indices claimed; each of them has completed. The first exception thrown by a task is
  // rethrown after all workers stopped.
  std::size_t Run(std::size_t n, const std::function<bool(std::size_t)>& claim,
                  const std::function<void(std::size_t)>& task);

 private:
  void Work();
  void Drain();

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  std::size_t generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  // The loop being run.
  std::size_t n_ = 0;
  const std::function<bool(std::size_t)>* claim_ = nullptr;
  const std::function<void(std::size_t)>* task_ = nullptr;
  std::atomic<std::size_t> next_{0};
  std::atomic<bool> closed_{false};
  std::atomic<std::size_t> claimed_{0};
  std::exception_ptr error_;
};

}  // namespace mpdm
