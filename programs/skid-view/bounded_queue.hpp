// A per-client outgoing queue with a fixed capacity that drops its oldest entry when full
// (docs/view.md, "Slow clients"): a browser or Foxglove client that reads slower than the Watch
// rate loses old frames instead of growing memory or holding up the other clients.
#pragma once
#include <cstddef>
#include <cstdint>
#include <deque>
#include <utility>

namespace skid::view {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : capacity_(capacity == 0 ? 1 : capacity) {}

  // Appends `value`; when the queue is full its oldest entry goes first (counted in dropped()).
  void push(T value) {
    if (items_.size() >= capacity_) {
      items_.pop_front();
      ++dropped_;
    }
    items_.push_back(std::move(value));
  }
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }
  std::size_t capacity() const { return capacity_; }
  T& front() { return items_.front(); }
  void pop() { items_.pop_front(); }
  void clear() { items_.clear(); }
  std::uint64_t dropped() const { return dropped_; }

 private:
  std::size_t capacity_;
  std::deque<T> items_;
  std::uint64_t dropped_ = 0;
};

}  // namespace skid::view
