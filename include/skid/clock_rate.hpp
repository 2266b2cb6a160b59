// How the trajectory clock runs (docs/safety.md, "Recovery and the trajectory clock"): the one
// description the daemon's clock steps by and the controller samples its reference window on.
#pragma once
#include <algorithm>

namespace skid {

// The clock's rate (trajectory seconds per second) growing at rate_per_s up to 1. Rate 1: the
// clock runs with time. A clock that ramps after a recovery moves the reference slower than its
// own schedule, and the controller's reference window moves with it.
struct ClockRate {
  double rate = 1.0;
  double rate_per_s = 0.0;

  // The trajectory time that passes in the next s seconds: the rate grows linearly until it
  // reaches 1 (after t1), then stays there, and the time is its integral. Rate 1 gives s itself,
  // so a clock that runs with time samples the stages on the schedule.
  double elapsed_s(double s) const {
    if (!ramping()) return std::min(rate, 1.0) * s;
    const double t1 = std::min(s, (1.0 - rate) / rate_per_s);
    return rate * t1 + 0.5 * rate_per_s * t1 * t1 + (s - t1);
  }
  // The rate s seconds on.
  double rate_after(double s) const {
    return ramping() ? std::min(1.0, rate + rate_per_s * s) : std::min(rate, 1.0);
  }
  // The same clock s seconds on.
  ClockRate after(double s) const { return ClockRate{rate_after(s), rate_per_s}; }

 private:
  bool ramping() const { return rate < 1.0 && rate_per_s > 0.0; }
};

}  // namespace skid
