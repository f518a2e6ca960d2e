#pragma once
// A fixed-capacity queue between two pipeline stages (several producers, one consumer). The
// capacity never grows: TryPush refuses an item when the queue is full (the caller drops it, whole,
// and counts it); Push waits for room instead (lossless replays: back-pressure on the producer).
// Close() wakes every waiter; a closed queue refuses items and Pop drains what is left.

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>

#include "core/error.h"

namespace glint::live {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) { GLINT_CHECK(capacity >= 1); }

  size_t capacity() const { return capacity_; }

  // False (the item is not taken) when the queue is full or closed.
  bool TryPush(T&& item) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_ || items_.size() >= capacity_) return false;
      items_.push_back(std::move(item));
      high_water_ = std::max(high_water_, items_.size());
    }
    not_empty_.notify_one();
    return true;
  }

  // Waits until there is room; false when the queue was closed first.
  bool Push(T&& item) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
      if (closed_) return false;
      items_.push_back(std::move(item));
      high_water_ = std::max(high_water_, items_.size());
    }
    not_empty_.notify_one();
    return true;
  }

  // The oldest item, waiting at most timeout_s; nullopt on timeout or when closed and empty.
  std::optional<T> Pop(double timeout_s) {
    std::optional<T> out;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      not_empty_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return closed_ || !items_.empty(); });
      if (items_.empty()) return std::nullopt;
      out.emplace(std::move(items_.front()));
      items_.pop_front();
    }
    not_full_.notify_one();
    return out;
  }

  void Close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    not_empty_.notify_all();
    not_full_.notify_all();
  }

  // Closed and drained: nothing will come out any more.
  bool Finished() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return closed_ && items_.empty();
  }

  // The most items ever waiting at once (never above capacity()).
  size_t high_water() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return high_water_;
  }

  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable not_empty_, not_full_;
  std::deque<T> items_;
  bool closed_ = false;
  size_t high_water_ = 0;
};

}  // namespace glint::live
