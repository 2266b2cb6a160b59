// The start gate over a run (docs/safety.md, "Start gate"): how long and why it held. Plain data
// collected from DaemonCore once the run is over, for skid-nmpcd's and skid-eval's summaries.
#pragma once
#include <string>
#include <vector>

#include "daemon_core/core.hpp"

namespace skid {

struct GateSummary {
  long blocked_cycles = 0;
  double held_s = 0.0;       // all holds together
  std::string last_reason;   // "" when the gate never refused
  double last_position_error_m = 0.0, last_heading_error_rad = 0.0;
  std::vector<GateHold> holds;  // in order; the open one last (a run that ended holding)
  long holds_dropped = 0;
};
GateSummary gate_summary(const DaemonCore& core);

}  // namespace skid
