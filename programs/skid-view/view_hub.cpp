#include "skid-view/view_hub.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "skid-view/foxglove_session.hpp"
#include "skid-view/page_session.hpp"
#include "skid-view/status_json.hpp"
#include "skid-view/watch_client.hpp"

namespace skid::view {

ViewHub::ViewHub(Footprint footprint, std::string daemon, HubLimits limits)
    : footprint_(footprint), daemon_(std::move(daemon)), limits_(limits) {
  link_.connected = false;
  link_.since_unix_ms = unix_ms_now();
  link_.daemon = daemon_;
  link_.error = "connecting";
}

void ViewHub::append(std::deque<std::array<double, 2>>* trail, const std::array<double, 2>& p) {
  if (!std::isfinite(p[0]) || !std::isfinite(p[1])) return;
  if (!trail->empty() && std::hypot(p[0] - trail->back()[0], p[1] - trail->back()[1]) < limits_.trail_spacing_m)
    return;
  trail->push_back(p);
  while (trail->size() > limits_.trail_max_points) trail->pop_front();
}

void ViewHub::on_status(const PreparedStatus& status) {
  if (status.mission_id != mission_id_) {  // a new mission (or none): its own trails
    mission_id_ = status.mission_id;
    reference_trail_.clear();
    estimate_trail_.clear();
  }
  if (!status.mission_id.empty()) append(&reference_trail_, status.reference_xy_m);
  if (status.has_pose) append(&estimate_trail_, status.estimate_xy_m);
  latest_page_message_ = status.page_message;
  last_status_unix_ms_ = unix_ms_now();
  const auto page = std::make_shared<const std::string>(status.page_message);
  for (const auto& p : pages_) p->send(page, false);
  for (const auto& f : foxglove_) f->publish(status.foxglove, status.timestamp_ns);
}

void ViewHub::on_link(const LinkState& link) {
  link_ = link;
  // The stall watch (main.cpp) counts from here until the first status arrives.
  if (link.connected) last_status_unix_ms_ = unix_ms_now();
  tick();
}

void ViewHub::tick() {
  if (link_.connected) return;
  const auto page = std::make_shared<const std::string>(page_link_message(link_));
  for (const auto& p : pages_) p->send(page, false);
  const std::uint64_t ns = static_cast<std::uint64_t>(unix_ms_now()) * 1000000ull;
  const FoxglovePayloads payloads = foxglove_link_payloads(link_, ns);
  for (const auto& f : foxglove_) f->publish(payloads, ns);
}

void ViewHub::add(const std::shared_ptr<PageSession>& page) { pages_.insert(page); }
void ViewHub::add(const std::shared_ptr<FoxgloveSession>& client) { foxglove_.insert(client); }

void ViewHub::remove(PageSession* page) {
  for (auto it = pages_.begin(); it != pages_.end(); ++it)
    if (it->get() == page) {
      pages_.erase(it);
      return;
    }
}

void ViewHub::remove(FoxgloveSession* client) {
  for (auto it = foxglove_.begin(); it != foxglove_.end(); ++it)
    if (it->get() == client) {
      foxglove_.erase(it);
      return;
    }
}

std::string ViewHub::hello_message() const {
  const nlohmann::json j = {{"type", "hello"},
                            {"daemon", daemon_},
                            {"footprint_length_m", footprint_.length_m},
                            {"footprint_width_m", footprint_.width_m}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string ViewHub::trail_message() const {
  nlohmann::json reference = nlohmann::json::array(), estimate = nlohmann::json::array();
  for (const auto& p : reference_trail_) reference.push_back({p[0], p[1]});
  for (const auto& p : estimate_trail_) estimate.push_back({p[0], p[1]});
  const nlohmann::json j = {{"type", "trail"}, {"mission_id", mission_id_},
                            {"reference", std::move(reference)}, {"estimate", std::move(estimate)}};
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string ViewHub::status_document() const {
  if (link_.connected && !latest_page_message_.empty()) return latest_page_message_;
  return page_link_message(link_);
}

}  // namespace skid::view
