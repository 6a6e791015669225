#include "mpdm/common/worker_pool.h"

#include <algorithm>

namespace mpdm {

WorkerPool::WorkerPool(int threads) {
  for (int i = 1; i < threads; ++i) threads_.emplace_back([this] { Work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

void WorkerPool::Drain() {
  while (!closed_.load(std::memory_order_acquire)) {
    const std::size_t i = next_.fetch_add(1, std::memory_order_acq_rel);
    if (i >= n_ || !(*claim_)(i)) {
      closed_.store(true, std::memory_order_release);
      break;
    }
    // Indices are handed out in order, so the claimed ones are always a prefix.
    std::size_t seen = claimed_.load(std::memory_order_relaxed);
    while (seen < i + 1 && !claimed_.compare_exchange_weak(seen, i + 1)) {
    }
    try {
      (*task_)(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
      closed_.store(true, std::memory_order_release);
    }
  }
}

void WorkerPool::Work() {
  std::size_t seen = 0;
  while (true) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    Drain();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --busy_;
    }
    done_.notify_all();
  }
}

std::size_t WorkerPool::Run(std::size_t n, const std::function<bool(std::size_t)>& claim,
                            const std::function<void(std::size_t)>& task) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n_ = n;
    claim_ = &claim;
    task_ = &task;
    next_.store(0);
    claimed_.store(0);
    closed_.store(false);
    error_ = nullptr;
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  wake_.notify_all();
  Drain();
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return busy_ == 0; });
  if (error_) std::rethrow_exception(error_);
  // An index past the end or refused by claim was fetched but not claimed.
  return std::min(claimed_.load(), n);
}

}  // namespace mpdm
