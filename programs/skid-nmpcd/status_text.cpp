#include "skid-nmpcd/status_text.hpp"

#include <cstdio>
#include <cstring>

namespace skid {

std::string gate_text(const GateHold& g) {
  if (!g.reason) return "";
  const bool heading = std::strcmp(g.reason, "start_heading_error") == 0;
  char buf[128];
  std::snprintf(buf, sizeof buf, "%s %.2f %s > %.2f", g.reason,
                heading ? g.heading_error_rad : g.position_error_m, heading ? "rad" : "m",
                heading ? g.max_heading_error_rad : g.max_position_error_m);
  return buf;
}

std::string mode_text(State state, const GateHold& g) {
  if (!g.open || !g.reason) return to_string(state);
  // WAIT_DATA is HOLD on the wire; after a recovery the gate holds in STOP.
  const char* mode = state == State::kWaitData ? "HOLD" : to_string(state);
  char buf[64];
  std::snprintf(buf, sizeof buf, ", held %.1f s)", g.held_s());
  return std::string(mode) + " (" + gate_text(g) + buf;
}

std::string estimator_text(const EstimatorReport& e) {
  char buf[192];
  std::snprintf(buf, sizeof buf,
                "fixes %ld gated %ld (%ld in a row, %.2f s) odometry %.2f s slip %.3f %.3f %.3f "
                "fix noise %.4f m %.4f rad",
                e.fixes_used, e.fixes_rejected, e.longest_gated_run, e.longest_gated_run_s,
                e.odometry_s, e.model_slip.radius_scale, e.model_slip.icr_expansion,
                e.model_slip.lateral_slip_gain, e.fix_noise_m, e.fix_noise_rad);
  return buf;
}

std::string status_text(const Event& e) {
  const unsigned long long rejected = e.pose_rejected + e.wheel_rejected;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                " t=%.1f s error %.3f m overruns %ld rejected %llu (bad_auth %llu) send errors %ld",
                e.traj_t_s, e.error_m, e.overruns, rejected,
                static_cast<unsigned long long>(e.bad_auth), e.send_errors);
  return (e.send_fault ? "FAULT (send) " : "") + mode_text(e.to, e.gate) + buf + " " +
         estimator_text(e.estimator);
}

}  // namespace skid
