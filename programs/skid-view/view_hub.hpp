// The state every client sees (docs/view.md): the latest status, the link to the daemon, the
// trails of reference points and estimates of the present mission, and the connected page and
// Foxglove sessions. Lives on the io thread only; the Watch thread hands it statuses through
// boost::asio::post.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <set>
#include <string>

#include "skid-view/footprint.hpp"
#include "skid-view/foxglove_protocol.hpp"
#include "skid-view/link_state.hpp"

namespace skid::view {

class PageSession;
class FoxgloveSession;

struct HubLimits {
  std::size_t max_pages = 32;
  std::size_t max_foxglove = 16;
  std::size_t trail_max_points = 20000;
  double trail_spacing_m = 0.05;  // a trail point only when the pose moved this far
};

// One status as the Watch thread prepared it (JSON and Foxglove payloads built off the io thread).
struct PreparedStatus {
  std::string page_message;
  FoxglovePayloads foxglove;
  std::uint64_t timestamp_ns = 0;
  std::string mission_id;
  std::array<double, 2> reference_xy_m{};
  std::array<double, 2> estimate_xy_m{};
  bool has_pose = false;
};

class ViewHub {
 public:
  ViewHub(Footprint footprint, std::string daemon, HubLimits limits);

  void on_status(const PreparedStatus& status);
  void on_link(const LinkState& link);
  // Four times a second: while the daemon is down, the link to every client (the page counts
  // the time since).
  void tick();

  bool accepts_page() const { return pages_.size() < limits_.max_pages; }
  bool accepts_foxglove() const { return foxglove_.size() < limits_.max_foxglove; }
  void add(const std::shared_ptr<PageSession>& page);
  void remove(PageSession* page);
  void add(const std::shared_ptr<FoxgloveSession>& client);
  void remove(FoxgloveSession* client);

  // What a new page gets before the next status.
  std::string hello_message() const;
  std::string trail_message() const;
  const std::string& latest_page_message() const { return latest_page_message_; }
  // GET /status.json: the latest status message, or the link message while down.
  std::string status_document() const;
  const LinkState& link() const { return link_; }
  const std::string& daemon() const { return daemon_; }
  std::int64_t last_status_unix_ms() const { return last_status_unix_ms_; }

 private:
  void append(std::deque<std::array<double, 2>>* trail, const std::array<double, 2>& p);

  Footprint footprint_;
  std::string daemon_;
  HubLimits limits_;
  LinkState link_;
  std::string latest_page_message_;
  std::int64_t last_status_unix_ms_ = 0;
  std::string mission_id_;
  std::deque<std::array<double, 2>> reference_trail_, estimate_trail_;
  std::set<std::shared_ptr<PageSession>> pages_;
  std::set<std::shared_ptr<FoxgloveSession>> foxglove_;
};

}  // namespace skid::view
