#include "runtime/rt.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cstring>

namespace skid::rt {

int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

PeriodicTimer::PeriodicTimer(int64_t period_ns) : period_ns_(period_ns > 0 ? period_ns : 1000000) {}

void PeriodicTimer::start(int64_t t0_ns) {
  next_ns_ = t0_ns;
  started_ = true;
}

void PeriodicTimer::resync() { next_ns_ = now_ns() + period_ns_; }

int64_t PeriodicTimer::wait() {
  if (!started_) start(now_ns() + period_ns_);
  const int64_t now = now_ns();
  if (now > next_ns_ + period_ns_) {
    // The previous cycle ran past the next deadline: skip the missed ones instead of bursting.
    const int64_t missed = (now - next_ns_) / period_ns_;
    ++overruns_;
    skipped_ += missed;
    next_ns_ += missed * period_ns_;
  } else if (now > next_ns_) {
    ++overruns_;  // late for this deadline, but it is still the right one to serve
  }
  if (now < next_ns_) {
    timespec ts;
    ts.tv_sec = static_cast<time_t>(next_ns_ / 1000000000LL);
    ts.tv_nsec = static_cast<long>(next_ns_ % 1000000000LL);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
  const int64_t deadline = next_ns_;
  next_ns_ += period_ns_;
  return deadline;
}

bool avoid_cpu(int cpu) {
  if (cpu < 0) return true;
  cpu_set_t set;
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return false;
  if (!CPU_ISSET(cpu, &set) || CPU_COUNT(&set) < 2) return true;
  CPU_CLR(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof(set), &set) == 0;
}

RtResult apply_rt_settings(const RtSettings& s) {
  RtResult r;
  // The CPU first, then the priority: a thread made SCHED_FIFO on its creator's CPU can be
  // preempted there (by a higher-priority thread that waits for it) before it moves away.
  if (s.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(s.cpu, &set);
    const int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (e != 0) {
      r.affinity_ok = false;
      r.messages += "CPU affinity to cpu " + std::to_string(s.cpu) + " not applied (" +
                    std::strerror(e) + "); running on any CPU\n";
    }
  }
  if (s.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = s.fifo_priority;
    const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (e != 0) {
      r.fifo_ok = false;
      r.messages += "SCHED_FIFO priority " + std::to_string(s.fifo_priority) +
                    " not applied (" + std::strerror(e) +
                    "); running with the default scheduler\n";
    }
  } else {
    // 0 is normal scheduling, also for a thread that inherited a real-time policy from the
    // thread that created it (the async solver thread is created by the SCHED_FIFO loop):
    // left alone, it would run at the loop's own priority. Lowering needs no privilege.
    int policy = SCHED_OTHER;
    sched_param cur{};
    if (pthread_getschedparam(pthread_self(), &policy, &cur) == 0 &&
        (policy == SCHED_FIFO || policy == SCHED_RR)) {
      sched_param sp{};
      sp.sched_priority = 0;
      const int e = pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
      if (e != 0) {
        r.fifo_ok = false;
        r.messages += std::string("normal scheduling not applied (") + std::strerror(e) +
                      "); running with the inherited real-time priority\n";
      }
    }
  }
  if (s.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      r.mlock_ok = false;
      r.messages += std::string("mlockall failed (") + std::strerror(errno) +
                    "); memory may be paged (raise `ulimit -l` or grant CAP_IPC_LOCK)\n";
    }
  }
  return r;
}

void prefault_stack(std::size_t bytes) {
  volatile unsigned char* buf = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (std::size_t i = 0; i < bytes; i += 4096) buf[i] = 0;
}

}  // namespace skid::rt
