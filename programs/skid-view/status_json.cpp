#include "skid-view/status_json.hpp"

#include <cmath>

namespace skid::view {

namespace {

// JSON has no NaN or infinity: a non-finite number is sent as null, which the page shows as "-".
nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

std::string mode_name(v1::Mode mode) {
  const std::string& name = v1::Mode_Name(mode);
  if (name.empty()) return "UNKNOWN";
  return name.rfind("MODE_", 0) == 0 ? name.substr(5) : name;
}

nlohmann::json status_fields(const v1::Status& s) {
  nlohmann::json j;
  j["daemon_time_s"] = number(s.daemon_time_s());
  j["mode"] = mode_name(s.mode());
  j["mode_code"] = static_cast<int>(s.mode());
  j["reason"] = s.reason();
  j["hold_reason"] = s.hold_reason();
  j["paused"] = s.paused();
  j["mission_id"] = s.mission_id();
  j["loaded_mission_id"] = s.loaded_mission_id();
  const auto& p = s.progress();
  j["trajectory_time_s"] = number(p.trajectory_time_s());
  j["duration_s"] = number(p.duration_s());
  j["distance_done_m"] = number(p.distance_done_m());
  j["distance_left_m"] = number(p.distance_left_m());
  j["eta_s"] = number(p.eta_s());
  j["progress"] = p.duration_s() > 0.0 ? number(p.trajectory_time_s() / p.duration_s()) : nlohmann::json();
  j["estimate_x_m"] = number(s.estimate().x_m());
  j["estimate_y_m"] = number(s.estimate().y_m());
  j["estimate_alpha_rad"] = number(s.estimate().alpha_rad());
  j["reference_x_m"] = number(s.reference().x_m());
  j["reference_y_m"] = number(s.reference().y_m());
  j["reference_alpha_rad"] = number(s.reference().alpha_rad());
  j["cross_track_m"] = number(s.error().cross_track_m());
  j["along_track_m"] = number(s.error().along_track_m());
  j["heading_error_rad"] = number(s.error().heading_rad());
  const auto& w = s.wheels();
  j["command_right_rad_s"] = number(w.command_right_rad_s());
  j["command_left_rad_s"] = number(w.command_left_rad_s());
  j["measured_right_rad_s"] = number(w.measured_right_rad_s());
  j["measured_left_rad_s"] = number(w.measured_left_rad_s());
  j["u_min_right_rad_s"] = number(w.u_min_right_rad_s());
  j["u_min_left_rad_s"] = number(w.u_min_left_rad_s());
  j["u_max_right_rad_s"] = number(w.u_max_right_rad_s());
  j["u_max_left_rad_s"] = number(w.u_max_left_rad_s());
  const auto& t = s.timing();
  j["cycles"] = t.cycles();
  j["overruns"] = t.overruns();
  j["cycle_p99_us"] = number(t.cycle_p99_us());
  j["cycle_max_us"] = number(t.cycle_max_us());
  j["fallbacks"] = t.fallbacks();
  j["gate_holding"] = s.gate().holding();
  j["gate_reason"] = s.gate().reason();
  j["gate_position_error_m"] = number(s.gate().position_error_m());
  j["gate_heading_error_rad"] = number(s.gate().heading_error_rad());
  j["has_pose"] = s.estimator().has_pose();
  j["fixes_used"] = s.estimator().fixes_used();
  j["fixes_rejected"] = s.estimator().fixes_rejected();
  j["lease_held"] = s.lease().held();
  j["lease_holder"] = s.lease().holder();
  j["lease_expires_in_s"] = number(s.lease().expires_in_s());
  if (s.results_size() > 0) {
    const auto& r = s.results(0);
    j["last_result"] = r.mission_id() + ": " + r.outcome() + (r.by().empty() ? "" : " by " + r.by()) +
                       (r.detail().empty() ? "" : " (" + r.detail() + ")");
  } else {
    j["last_result"] = "";
  }
  return j;
}

nlohmann::json link_fields(const LinkState& link) {
  return {{"connected", link.connected},
          {"since_unix_ms", link.since_unix_ms},
          {"daemon", link.daemon},
          {"error", link.error}};
}

std::string page_status_message(const v1::Status& status, const LinkState& link) {
  nlohmann::json plan = nlohmann::json::array();
  for (const auto& p : status.plan())
    plan.push_back({number(p.x_m()), number(p.y_m()), number(p.alpha_rad())});
  const nlohmann::json j = {{"type", "status"}, {"link", link_fields(link)},
                            {"status", status_fields(status)}, {"plan", std::move(plan)}};
  // Invalid UTF-8 in a daemon string is replaced, never an exception on the io thread.
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string page_link_message(const LinkState& link) {
  const nlohmann::json j = {{"type", "link"}, {"link", link_fields(link)}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace skid::view
