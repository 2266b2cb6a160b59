// Lock-free single-producer single-consumer ring of fixed capacity: the real-time loop pushes
// events (never blocks: a full queue drops the event and counts it); a slow thread pops them.
#pragma once
#include <array>
#include <atomic>
#include <cstddef>

namespace skid {

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert((Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two");

 public:
  // Producer side. Returns false (and counts) when full.
  bool push(const T& v) {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) >= Capacity) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    buf_[h & (Capacity - 1)] = v;
    head_.store(h + 1, std::memory_order_release);
    return true;
  }
  // Consumer side.
  bool pop(T* out) {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    *out = buf_[t & (Capacity - 1)];
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }
  long dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  std::array<T, Capacity> buf_{};
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
  std::atomic<long> dropped_{0};
};

}  // namespace skid
