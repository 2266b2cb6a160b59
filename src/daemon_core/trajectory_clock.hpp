// The trajectory time a mission's reference is tracked at (docs/safety.md, "Recovery and the
// trajectory clock"): it starts at a join (0, the nearest point, the paused point, a splice's),
// advances with RUN's time at a rate that ramps to 1 after a recovery from the platform's speed,
// or keeps the schedule's own time on the catch_up clock; it never passes the trajectory's end.
#pragma once
#include <algorithm>

#include "skid/clock_rate.hpp"

namespace skid {

class TrajectoryClock {
 public:
  double time_s() const { return t_s_; }
  // A run of a mission starts again: time 0, rate 1.
  void reset() {
    t_s_ = 0.0;
    rate_ = ClockRate{};
  }
  // RUN joins the reference here (the start gate's join, a splice's).
  void join(double t_s) { t_s_ = t_s; }
  // RUN's time step: the trajectory time dt_s passes at the ramping rate, which then has grown.
  void advance(double dt_s) {
    t_s_ += rate_.elapsed_s(dt_s);
    rate_ = rate_.after(dt_s);
  }
  // The catch_up clock: the schedule's time, up to the trajectory's end.
  void keep_schedule(double dt_s, double duration_s) {
    if (t_s_ < duration_s) t_s_ = std::min(t_s_ + dt_s, duration_s);
  }
  // A ramp from `rate` (in [0, 1)) growing at rate_per_s; rate 1: no ramp.
  void ramp_from(double rate, double rate_per_s) { rate_ = ClockRate{rate, rate_per_s}; }
  // How the clock runs from now (the controller plans on it).
  const ClockRate& rate() const { return rate_; }

 private:
  double t_s_ = 0.0;
  ClockRate rate_;
};

}  // namespace skid
