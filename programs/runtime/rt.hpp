// Real-time helpers for the daemon and the simulator: monotonic clock, an absolute-deadline
// periodic timer that counts overruns, and optional SCHED_FIFO / CPU affinity / mlockall that
// each report failure so the caller can degrade instead of dying.
#pragma once
#include <cstdint>
#include <string>

namespace skid::rt {

// CLOCK_MONOTONIC [ns].
int64_t now_ns();
inline double ns_to_s(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

// Periodic wake-ups at t0 + k * period with clock_nanosleep(TIMER_ABSTIME). A cycle that ends
// after its next deadline is an overrun; the missed deadlines are skipped (never replayed in a
// burst) and counted.
class PeriodicTimer {
 public:
  explicit PeriodicTimer(int64_t period_ns);
  void start(int64_t t0_ns);          // first deadline
  // Sleep until the next deadline; returns the deadline that was waited for [ns].
  int64_t wait();
  // Re-anchor after a deliberate long pause (start-up solve): the next deadline is now + period.
  void resync();
  int64_t period_ns() const { return period_ns_; }
  long overruns() const { return overruns_; }
  long skipped() const { return skipped_; }

 private:
  int64_t period_ns_;
  int64_t next_ns_ = 0;
  bool started_ = false;
  long overruns_ = 0;
  long skipped_ = 0;
};

struct RtSettings {
  int fifo_priority = 0;  // 0: normal scheduling (SCHED_OTHER, also if inherited FIFO), 1..99: SCHED_FIFO
  int cpu = -1;           // -1: no affinity
  bool lock_memory = false;
};

struct RtResult {
  bool fifo_ok = true, affinity_ok = true, mlock_ok = true;
  std::string messages;  // one line per failure (empty when all requested settings applied)
};

// Applies the settings to the calling thread (priority, affinity) and the process (mlockall).
RtResult apply_rt_settings(const RtSettings& s);

// Keeps the calling thread, and the threads it starts from now on, off `cpu` (when the machine
// has another CPU): the interfaces' threads then never share the real-time loop's CPU. -1 or a
// single CPU: nothing. Best effort; false when the affinity could not be set.
bool avoid_cpu(int cpu);

// Touch `bytes` of stack so page faults happen now, not in the loop.
void prefault_stack(std::size_t bytes = 256 * 1024);

}  // namespace skid::rt
