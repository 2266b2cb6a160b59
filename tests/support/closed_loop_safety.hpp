// The hazard invariants every closed-loop run must hold (docs/safety.md), one definition for every
// closed-loop suite: the run started, every command sent is finite, inside the wheel bounds and
// above the floor of its stage, the stream changes by at most du per second (the first command
// of each start from the measured speeds included), the controller's own plan within du, and RUN
// begins only inside the start gate. Tracking bounds stay with each test. Header-only.
#pragma once
#include <gtest/gtest.h>

#include <string>

#include "daemon_core/closed_loop.hpp"
#include "skid/ocp.hpp"

namespace skid {

inline void expect_safe(const ClosedLoopResult& r, const OcpParams& ocp, const std::string& what = "") {
  const double du = ocp.du_max.maxCoeff();
  EXPECT_TRUE(r.error.empty()) << what << r.error;
  EXPECT_GT(r.cycles, 0) << what;
  EXPECT_GT(r.run_entries, 0) << what;
  EXPECT_EQ(r.non_finite, 0) << what;
  EXPECT_EQ(r.commands_out_of_bounds, 0) << what;
  EXPECT_LE(r.max_stream_rate_rad_s2, du + 1e-6) << what;
  EXPECT_LE(r.max_command_rate_rad_s2, du + 1e-6) << what;
  EXPECT_LE(r.run_entry_position_error_m, r.gate_max_position_error_m + 1e-9) << what;
  EXPECT_LE(r.run_entry_heading_error_rad, r.gate_max_heading_error_rad + 1e-9) << what;
}

// A run in which nothing went wrong: its only mode changes are the start, the end of the
// trajectory and its completion (no DECEL or STOP for a fault, no off-path stop).
inline void expect_no_fault(const ClosedLoopResult& r, const std::string& what = "") {
  for (const ModeChange& m : r.mode_changes) {
    const std::string reason = m.reason;
    EXPECT_TRUE(reason == "started" || reason == "end_of_trajectory" || reason == "trajectory_complete")
        << what << "mode change to " << to_string(m.to) << " (" << reason << ") at " << m.time_s << " s";
  }
}

}  // namespace skid
