// The core's records as JSON, the same in every program's --summary-json (skid-nmpcd's summary,
// skid-eval's; docs/daemon.md, "Summary").
#pragma once
#include <vector>

#include "daemon_core/core.hpp"
#include "daemon_core/gate_summary.hpp"
#include "runtime/summary_json.hpp"

namespace skid {

Json to_json(const GateSummary& g);
// [{"time_s", "from", "to", "reason", "trajectory_time_s", "wheel_age_s"[, "path_error_m",
// "path_heading_error_rad"]}, ...]: the off-path guard's errors only where it tripped.
Json json_mode_changes(const std::vector<ModeChange>& changes);

}  // namespace skid
