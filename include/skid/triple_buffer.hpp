// A single-producer / single-consumer triple buffer: the writer always has a slot of its own to
// fill, the reader always has a complete snapshot to read, and a hand-over is one atomic
// exchange on each side. Neither side waits for the other or allocates; the reader sees the
// newest published value and may skip older ones (docs/daemon.md, "solver.threading").
//
//   writer: T& s = tb.back(); fill s completely; tb.publish();
//   reader: if (tb.update()) use(tb.front());  // front() stays valid until the next update()
//
// Header-only and thread-agnostic (no threads are started here): the core may hold one.
#pragma once
#include <atomic>
#include <cstdint>

namespace skid {

template <typename T>
class TripleBuffer {
 public:
  TripleBuffer() = default;
  // Every slot starts as a copy of `initial` (e.g. vectors sized once, so that later fills do
  // not allocate).
  explicit TripleBuffer(const T& initial) : slots_{initial, initial, initial} {}
  TripleBuffer(const TripleBuffer&) = delete;
  TripleBuffer& operator=(const TripleBuffer&) = delete;

  // Writer side (one thread). The slot holds an older value: overwrite all of it.
  T& back() { return slots_[back_]; }
  // Hands the back slot over as the newest value; the writer gets the spare slot back.
  void publish() {
    // acq_rel: the writes to the slot happen-before the reader's acquire of it, and the slot
    // the writer gets back is no longer being read.
    const uint8_t old = middle_.exchange(static_cast<uint8_t>(back_ | kFresh),
                                         std::memory_order_acq_rel);
    back_ = old & kIndex;
  }

  // Reader side (one thread). True when a newer value was taken into front().
  bool update() {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old & kIndex;
    return true;
  }
  // The newest value taken by update() (the initial value before the first one).
  const T& front() const { return slots_[front_]; }

 private:
  static constexpr uint8_t kIndex = 0x3, kFresh = 0x4;
  T slots_[3] = {};
  // Index of the spare slot between the two sides, with kFresh when it holds an unread value.
  // Each on its own cache line: the two sides do not slow each other down (false sharing).
  alignas(64) std::atomic<uint8_t> middle_{1};
  alignas(64) uint8_t back_ = 0;   // writer's slot
  alignas(64) uint8_t front_ = 2;  // reader's slot
  static_assert(std::atomic<uint8_t>::is_always_lock_free, "the hand-over must not lock");
};

}  // namespace skid
