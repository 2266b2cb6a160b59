#include "runtime/core_json.hpp"

#include <cmath>

namespace skid {

Json to_json(const GateSummary& g) {
  Json holds = Json::array();
  for (const GateHold& h : g.holds)
    holds.push_back(Json{{"start_s", h.start_s}, {"end_s", h.end_s}, {"held_s", h.held_s()},
                         {"reason", h.reason ? h.reason : ""}, {"cycles", h.cycles},
                         {"position_error_m", h.position_error_m},
                         {"heading_error_rad", h.heading_error_rad},
                         {"max_position_error_m", h.max_position_error_m},
                         {"max_heading_error_rad", h.max_heading_error_rad},
                         {"join_time_s", h.join_time_s},
                         {"end", h.open ? "holding" : h.passed ? "passed" : "stop"}});
  return Json{{"blocked_cycles", g.blocked_cycles}, {"held_s", g.held_s},
              {"last_reason", g.last_reason}, {"last_position_error_m", g.last_position_error_m},
              {"last_heading_error_rad", g.last_heading_error_rad}, {"holds", holds},
              {"holds_dropped", g.holds_dropped}};
}

Json json_mode_changes(const std::vector<ModeChange>& changes) {
  Json out = Json::array();
  for (const ModeChange& m : changes) {
    Json c{{"time_s", m.time_s}, {"from", to_string(m.from)},
           {"to", to_string(m.to)}, {"reason", m.reason},
           {"trajectory_time_s", m.trajectory_time_s},
           {"wheel_age_s", m.wheel_age_s}};
    if (std::isfinite(m.path_error_m)) {
      c["path_error_m"] = m.path_error_m;
      c["path_heading_error_rad"] = m.path_heading_error_rad;
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace skid
