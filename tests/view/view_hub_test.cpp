// ViewHub without sockets (programs/skid-view/view_hub.hpp, docs/view.md "The page"): the trails of
// the
// present mission (spacing, cap, a new mission starts new ones), what /status.json says up and
// down.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "skid-view/view_hub.hpp"

namespace skid::view {
namespace {

PreparedStatus at(const std::string& mission, double x_m, double y_m) {
  PreparedStatus s;
  s.page_message = R"({"type":"status"})";
  s.mission_id = mission;
  s.reference_xy_m = {x_m, y_m};
  s.estimate_xy_m = {x_m, y_m + 0.25};
  s.has_pose = true;
  return s;
}

nlohmann::json trail(const ViewHub& hub) { return nlohmann::json::parse(hub.trail_message()); }

TEST(ViewHub, TrailsOfThePresentMission) {
  HubLimits limits;
  limits.trail_max_points = 5;
  limits.trail_spacing_m = 0.1;
  ViewHub hub(Footprint{}, "127.0.0.1:50051", limits);
  hub.on_status(at("m1", 0.0, 0.0));
  hub.on_status(at("m1", 0.05, 0.0));  // closer than the spacing: not kept
  hub.on_status(at("m1", 0.2, 0.0));
  auto t = trail(hub);
  EXPECT_EQ(t["mission_id"], "m1");
  EXPECT_EQ(t["reference"].size(), 2u);
  EXPECT_EQ(t["estimate"].size(), 2u);
  for (int k = 0; k < 10; ++k) hub.on_status(at("m1", 1.0 + k, 0.0));
  t = trail(hub);
  ASSERT_EQ(t["reference"].size(), 5u);  // the cap drops the oldest
  EXPECT_DOUBLE_EQ(t["reference"][4][0].get<double>(), 10.0);
  hub.on_status(at("m2", 50.0, 0.0));  // a new mission: new trails
  t = trail(hub);
  EXPECT_EQ(t["mission_id"], "m2");
  EXPECT_EQ(t["reference"].size(), 1u);
  hub.on_status(at("", 60.0, 0.0));  // no mission: no reference trail, the estimate's only
  t = trail(hub);
  EXPECT_EQ(t["reference"].size(), 0u);
  EXPECT_EQ(t["estimate"].size(), 1u);
  PreparedStatus bad = at("", std::nan(""), 0.0);
  bad.estimate_xy_m = {std::nan(""), 1.0};
  hub.on_status(bad);  // non-finite points are not kept
  EXPECT_EQ(trail(hub)["estimate"].size(), 1u);
}

TEST(ViewHub, StatusDocumentUpAndDown) {
  ViewHub hub(Footprint{}, "127.0.0.1:50051", HubLimits{});
  auto doc = nlohmann::json::parse(hub.status_document());
  EXPECT_EQ(doc["type"], "link");  // nothing yet: connecting
  EXPECT_FALSE(doc["link"]["connected"].get<bool>());
  LinkState up;
  up.connected = true;
  up.daemon = "127.0.0.1:50051";
  hub.on_link(up);
  hub.on_status(at("m1", 0.0, 0.0));
  EXPECT_EQ(nlohmann::json::parse(hub.status_document())["type"], "status");
  LinkState down;
  down.error = "Socket closed";
  hub.on_link(down);
  doc = nlohmann::json::parse(hub.status_document());
  EXPECT_EQ(doc["type"], "link");
  EXPECT_EQ(doc["link"]["error"], "Socket closed");
  const auto hello = nlohmann::json::parse(hub.hello_message());
  EXPECT_DOUBLE_EQ(hello["footprint_width_m"].get<double>(), 2.3);
}

}  // namespace
}  // namespace skid::view
