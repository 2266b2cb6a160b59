// A reference's moving ends fitted to the platform's state (docs/references.md, "Ends"): a
// ramp from the measured speed at the start, to rest at the end (src/trajectory/ramp.cpp).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// The platform's state where a reference begins (docs/references.md, "Ends"): the
// preparation fits the reference's start to it. A process that starts from HOLD (skid-nmpcd at
// start-up, skid-eval's plant) starts at rest.
struct PlatformStart {
  double speed_mps = 0.0;  // along the heading, signed
};

// What ramp_moving_ends did (speeds signed, along the heading).
struct RampReport {
  bool start = false, end = false;   // which end was ramped
  bool too_short = false;            // both ramps do not fit: left as it is (warned)
  double start_speed_mps = 0.0;      // the original's speed at its start
  double from_speed_mps = 0.0;       // the platform's, where the ramp starts
  double end_speed_mps = 0.0;        // the original's speed at its end
  double start_ramp_s = 0.0, end_ramp_s = 0.0;
  double lead_still_s = 0.0, trail_still_s = 0.0;  // standstill dropped at the start, the end
  double added_s = 0.0;              // new duration minus old
  bool ramped() const { return start || end || too_short || lead_still_s > 0.0 || trail_still_s > 0.0; }
};

// A standstill at either end of the reference (within 1 mm and 1 mrad of the end pose) is
// dropped: the platform waits in HOLD or at the end anyway, and forward only it cannot stand in
// RUN. A reference that starts faster than the platform moves (start.speed_mps) begins with a ramp
// from the platform's speed to its own at 90 % of the wheel acceleration bound (its wheel
// speeds at the start through the model), the rest of the schedule later by what the ramp
// loses; one that ends moving comes to rest the same way. Only the schedule changes (a time
// map): the path and its heading are the original's. Returned unchanged when both ends already
// match (a start from rest, a platform already at the speed) or when the ramps do not fit in
// the original (report->too_short). The result owns `original`; its name is the original's.
std::unique_ptr<Trajectory> ramp_moving_ends(std::unique_ptr<Trajectory> original,
                                             const Model& model, const OcpParams& ocp,
                                             const PlatformStart& start, RampReport* report);

// "ends not ramped" or one line per ramped end, then the total.
std::string ramp_text(const RampReport& report);

// How fast a time map's rate tau' may grow [1/s] at reference sample r: the wheel speeds scale
// with tau', so share of the smaller acceleration bound over the faster wheel's speed (through
// the model). +inf at rest. The prepared ends' ramps and the daemon's clock ramp use it.
double time_map_rate_per_s(const ReferenceSample& r, const Model& model, const OcpParams& ocp,
                           double share);

}  // namespace skid
