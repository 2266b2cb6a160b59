#include "daemon_core/gate_summary.hpp"

namespace skid {

GateSummary gate_summary(const DaemonCore& core) {
  const CoreCounters& cc = core.counters();
  GateSummary g;
  g.blocked_cycles = cc.gate_blocked_cycles;
  g.held_s = cc.gate_held_s;
  g.last_reason = cc.gate_last_reason ? cc.gate_last_reason : "";
  g.last_position_error_m = cc.gate_last_position_error_m;
  g.last_heading_error_rad = cc.gate_last_heading_error_rad;
  g.holds = core.gate_holds();
  if (core.gate_hold().open) {
    g.holds.push_back(core.gate_hold());
    g.held_s += core.gate_hold().held_s();
  }
  g.holds_dropped = cc.gate_holds_dropped;
  return g;
}

}  // namespace skid
