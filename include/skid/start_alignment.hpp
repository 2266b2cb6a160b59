// Turning in place before the schedule starts (docs/drive_direction.md, "Starting off the
// reference heading"). Bidirectional, a start far off the reference heading turns in place; the
// wheels' acceleration bound (du on the sent stream) makes that take seconds, and a reference
// that runs on meanwhile leaves the platform behind, to be caught up at u_max. So at each start
// the trajectory clock waits at its join time until the heading error is within
// drive.align_heading_rad, then runs for good (until the next start). Forward only the start
// gate's heading limit holds the platform instead (docs/safety.md, "Start gate"). No I/O, no clock.
#pragma once
#include <cmath>

#include "skid/ocp.hpp"
#include "skid/types.hpp"

namespace skid {

class StartAlignment {
 public:
  // A start (first RUN or a recovery): bidirectional, the clock waits until aligned.
  void begin(const OcpParams& ocp) {
    waiting_ = ocp.direction == DriveDirection::kBidirectional;
    limit_rad_ = ocp.align_heading_rad;
  }
  // One control cycle with the estimated and the reference heading at the (waiting) trajectory
  // time: true while the clock waits. A non-finite heading keeps it waiting.
  bool wait(double estimated_heading_rad, double reference_heading_rad) {
    if (waiting_ && std::abs(wrap_angle(estimated_heading_rad - reference_heading_rad)) <= limit_rad_)
      waiting_ = false;
    return waiting_;
  }
  bool waiting() const { return waiting_; }

 private:
  bool waiting_ = false;
  double limit_rad_ = 0.0;
};

}  // namespace skid
