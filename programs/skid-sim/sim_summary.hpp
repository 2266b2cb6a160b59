// skid-sim's --summary-json (docs/daemon.md, "Summary"): skid-eval's shape (trajectories[0]:
// tracking against ground truth and the delivered VSLAM fixes, the loop's cycle time) and a
// "simulator" section (commands per mode and reason, gaps, timeouts, lag behind the newest
// wheel sample). After SimLoop::run.
#pragma once
#include "skid-sim/sim_loop.hpp"
#include "runtime/summary_json.hpp"

namespace skid {

Json sim_summary(const SimLoop& loop, const Plant& plant, const Trajectory& traj);

}  // namespace skid
