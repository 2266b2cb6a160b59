// The solver's hand-over (skid/triple_buffer.hpp) under contention: a writer and a reader thread,
// millions of hand-overs. Every value the reader sees must be one the writer wrote whole (the
// payload is a pattern derived from its sequence number, so a torn read, a slot overwritten
// while read, shows as a mismatch) and the sequence never goes back.
#include "skid/triple_buffer.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>

namespace skid {
namespace {

// Large enough that a copy takes many stores (a torn read needs a window to show in).
struct Payload {
  uint64_t seq = 0;
  std::array<uint64_t, 61> words{};
  uint64_t seq_again = 0;
};
uint64_t pattern(uint64_t seq, std::size_t i) { return seq * 0x9E3779B97F4A7C15ull + i; }

TEST(TripleBuffer, SingleThreadedHandOverIsNewestValueOnly) {
  TripleBuffer<int> tb(-1);
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.front(), -1);
  tb.back() = 1;
  tb.publish();
  tb.back() = 2;
  tb.publish();  // replaces the unread 1
  EXPECT_TRUE(tb.update());
  EXPECT_EQ(tb.front(), 2);
  EXPECT_FALSE(tb.update());
  EXPECT_EQ(tb.front(), 2);  // still readable
  for (int i = 3; i < 20; ++i) {  // every slot goes round; the writer never gets the reader's slot
    tb.back() = i;
    tb.publish();
    EXPECT_TRUE(tb.update());
    EXPECT_EQ(tb.front(), i);
  }
}

TEST(TripleBuffer, EveryReadIsAWholeSnapshotUnderContention) {
  // At least this many writes, and on until the reader has taken a million values or the time
  // limit is up. A read happens only while both threads run at once, which on a loaded machine is
  // seldom: 277 000 reads against 68 million writes in 30 s at load 9 on 2 cores, 12 094 in 10 s
  // under ThreadSanitizer. The reads asserted (that the test checked something): 1 000.
  constexpr uint64_t kMinWrites = 2'000'000, kEnoughReads = 1'000'000, kMinReads = 1'000;
  constexpr auto kTimeLimit = std::chrono::seconds(10);
  TripleBuffer<Payload> tb;
  std::atomic<bool> done{false};
  std::atomic<uint64_t> taken{0};
  uint64_t written = 0;
  const auto start = std::chrono::steady_clock::now();
  std::thread writer([&] {
    for (uint64_t s = 1;; ++s) {
      Payload& p = tb.back();
      p.seq = s;
      for (std::size_t i = 0; i < p.words.size(); ++i) p.words[i] = pattern(s, i);
      p.seq_again = s;
      tb.publish();
      written = s;
      if (s >= kMinWrites && (taken.load(std::memory_order_relaxed) >= kEnoughReads ||
                              std::chrono::steady_clock::now() - start > kTimeLimit))
        break;
    }
    done.store(true, std::memory_order_release);
  });
  uint64_t last = 0, reads = 0, torn = 0, backwards = 0, repeats = 0;
  auto check = [&] {
    const Payload& p = tb.front();
    ++reads;
    bool whole = p.seq == p.seq_again;
    for (std::size_t i = 0; i < p.words.size() && whole; ++i) whole = p.words[i] == pattern(p.seq, i);
    torn += !whole;
    backwards += p.seq < last;
    repeats += p.seq == last;  // update() said "newer": the same value twice is a defect too
    last = p.seq;
  };
  while (!done.load(std::memory_order_acquire)) {
    if (tb.update()) {
      check();
      taken.store(reads, std::memory_order_relaxed);
    }
  }
  if (tb.update()) check();
  writer.join();
  EXPECT_EQ(torn, 0u) << "of " << reads << " reads";
  EXPECT_EQ(backwards, 0u);
  EXPECT_EQ(repeats, 0u);
  EXPECT_EQ(last, written) << "the last value written is the one left to read";
  // Both sides ran at once (otherwise the test checked nothing): the reader took many values.
  EXPECT_GE(reads, kMinReads) << "in " << written << " writes";
}

}  // namespace
}  // namespace skid
