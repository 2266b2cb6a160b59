// trajectory.rest_ends: creep (docs/rescale.md, "Starting and stopping forward only"): the ends
// of a forward-only reference retimed to the creep speed (src/trajectory/creep.cpp).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// trajectory.rest_ends: creep (docs/rescale.md, "Starting and stopping forward only"): what
// creep_rest_ends retimed. Times are the original's unless "new".
struct CreepReport {
  bool start = false, end = false;  // which end was retimed
  double start_creep_mps = 0.0, start_accel_mps2 = 0.0;
  double start_join_s = 0.0;      // where the retimed start joins the original schedule
  double start_new_join_s = 0.0;  // ... at this retimed time
  double end_creep_mps = 0.0, end_accel_mps2 = 0.0;
  double end_join_s = 0.0;              // where the retimed end leaves the original schedule
  double end_length_s = 0.0;            // the retimed end's duration (from end_join_s to rest)
  double end_original_length_s = 0.0;   // ... the original's
  double saved_s = 0.0;                 // old duration minus new
  bool retimed() const { return start || end; }
};

// Forward only with u_min > 0: a reference that leaves rest (or comes to rest) slower than the
// creep speed, the slowest at which its slower feed-forward wheel turns at 105 % of u_min on the
// path's curvature there, is retimed at that end: from rest at 90 % of the wheel acceleration
// bound to the creep speed, held until the original schedule is as fast, then the original
// schedule (earlier by the time saved); the end mirrors it. The path, and the heading at rest,
// are the original's. Without it the platform, which cannot go below u_min, runs ahead of the
// reference for the first seconds (the start transient). Bidirectional drives, u_min 0, a
// reverse leg at an end or a turn there too tight for u_min: that end is left as it is. The
// result owns `original` (returned unchanged when nothing is retimed); its name is the
// original's.
std::unique_ptr<Trajectory> creep_rest_ends(std::unique_ptr<Trajectory> original,
                                            const Model& model, const OcpParams& ocp,
                                            CreepReport* report);

// "ends not retimed" or one line per retimed end, then the total.
std::string creep_text(const CreepReport& report);

}  // namespace skid
