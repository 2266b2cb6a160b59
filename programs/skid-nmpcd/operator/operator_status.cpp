#include "skid-nmpcd/operator/operator_status.hpp"

#include <algorithm>
#include <cmath>

namespace skid {

operator_v1::Mode mode_of(State state) {
  switch (state) {
    case State::kWaitData: return operator_v1::MODE_WAIT_DATA;
    case State::kRun: return operator_v1::MODE_RUN;
    case State::kDecel: return operator_v1::MODE_DECEL;
    case State::kStop: return operator_v1::MODE_STOP;
    case State::kFinished: return operator_v1::MODE_FINISHED;
  }
  return operator_v1::MODE_UNKNOWN;
}

FrameError frame_error(const Pose& estimate, const Pose& reference) {
  const double dx = estimate(0) - reference(0), dy = estimate(1) - reference(1);
  const double c = std::cos(reference(2)), s = std::sin(reference(2));
  FrameError e;
  e.along_m = c * dx + s * dy;
  e.cross_m = -s * dx + c * dy;
  e.heading_rad = wrap_angle(estimate(2) - reference(2));
  return e;
}

namespace {
void set_pose(const Pose& p, operator_v1::Pose2* out) {
  out->set_x_m(p(0));
  out->set_y_m(p(1));
  out->set_alpha_rad(p(2));
}
const char* text(const char* s) { return s ? s : ""; }
}  // namespace

void fill_status(const LoopSnapshot& s, const InterfaceState& interface,
                 operator_v1::Status* status) {
  status->Clear();
  status->set_daemon_time_s(s.time_s);
  status->set_mode(mode_of(s.state));
  status->set_reason(text(s.reason));
  if (s.state == State::kWaitData || s.state == State::kStop)
    status->set_hold_reason(text(s.hold_reason));
  status->set_paused(s.paused);
  status->set_mission_id(s.mission_id.c_str());
  status->set_loaded_mission_id(interface.loaded_mission_id);

  operator_v1::Progress* progress = status->mutable_progress();
  progress->set_trajectory_time_s(s.trajectory_time_s);
  progress->set_duration_s(s.duration_s);
  progress->set_distance_done_m(s.done_m);
  progress->set_distance_left_m(std::max(0.0, s.length_m - s.done_m));
  progress->set_eta_s(std::max(0.0, s.duration_s - s.trajectory_time_s));

  if (s.has_estimate) {
    set_pose(s.estimate, status->mutable_estimate());
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) status->add_covariance(s.covariance(r, c));
  }
  set_pose(s.reference, status->mutable_reference());
  if (s.has_estimate && s.mission_id.c_str()[0] != '\0') {
    const FrameError e = frame_error(s.estimate, s.reference);
    status->mutable_error()->set_along_track_m(e.along_m);
    status->mutable_error()->set_cross_track_m(e.cross_m);
    status->mutable_error()->set_heading_rad(e.heading_rad);
  }

  // WheelSpeeds: (right, left), as on the wire (docs/protocol.md).
  operator_v1::Wheels* w = status->mutable_wheels();
  w->set_command_right_rad_s(s.command(0));
  w->set_command_left_rad_s(s.command(1));
  w->set_measured_right_rad_s(s.measured(0));
  w->set_measured_left_rad_s(s.measured(1));
  w->set_u_min_right_rad_s(s.u_lower(0));
  w->set_u_min_left_rad_s(s.u_lower(1));
  w->set_u_max_right_rad_s(s.u_max(0));
  w->set_u_max_left_rad_s(s.u_max(1));

  const int plan = std::clamp(s.plan_size, 0, LoopSnapshot::kMaxPlan);
  for (int k = 0; k < plan; ++k) set_pose(s.plan[static_cast<size_t>(k)], status->add_plan());

  operator_v1::Timing* timing = status->mutable_timing();
  timing->set_cycles(s.cycles);
  timing->set_overruns(s.overruns);
  timing->set_cycle_p99_us(s.cycle_p99_us);
  timing->set_cycle_max_us(s.cycle_max_us);
  timing->set_fallbacks(s.fallbacks);

  operator_v1::Gate* gate = status->mutable_gate();
  gate->set_holding(s.gate.open);
  gate->set_reason(text(s.gate.reason));
  gate->set_position_error_m(s.gate.position_error_m);
  gate->set_heading_error_rad(s.gate.heading_error_rad);

  operator_v1::EstimatorState* est = status->mutable_estimator();
  est->set_has_pose(s.estimator.has_pose);
  est->set_fixes_used(s.estimator.fixes_used);
  est->set_fixes_rejected(s.estimator.fixes_rejected);
  est->set_longest_gated_run(s.estimator.longest_gated_run);
  est->set_odometry_s(s.estimator.odometry_s);
  est->set_radius_scale(s.estimator.model_slip.radius_scale);
  est->set_icr_expansion(s.estimator.model_slip.icr_expansion);
  est->set_fix_noise_m(s.estimator.fix_noise_m);

  operator_v1::LeaseState* lease = status->mutable_lease();
  lease->set_held(interface.lease_held);
  lease->set_holder(interface.lease_holder);
  lease->set_expires_in_s(interface.lease_expires_in_s);

  const int results = std::clamp(s.result_count, 0, LoopSnapshot::kMaxResults);
  for (int i = 0; i < results; ++i) {
    const MissionResult& r = s.results[static_cast<size_t>(i)];
    operator_v1::MissionResult* out = status->add_results();
    out->set_mission_id(r.mission_id.c_str());
    out->set_outcome(text(r.outcome));
    out->set_by(r.by.c_str());
    out->set_detail(text(r.detail));
  }
}

}  // namespace skid
