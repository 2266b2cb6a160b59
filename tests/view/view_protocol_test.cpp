// skid-view's pieces without sockets (docs/view.md): the drop-oldest client queue, the Foxglove
// protocol's client messages and frames, and the status as JSON.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "skid-view/bounded_queue.hpp"
#include "skid-view/foxglove_protocol.hpp"
#include "skid-view/status_json.hpp"

namespace skid::view {
namespace {

TEST(BoundedQueue, DropsTheOldestWhenFull) {
  BoundedQueue<int> q(3);
  for (int i = 0; i < 5; ++i) q.push(i);
  EXPECT_EQ(q.size(), 3u);
  EXPECT_EQ(q.dropped(), 2u);
  EXPECT_EQ(q.front(), 2);
  q.pop();
  EXPECT_EQ(q.front(), 3);
  BoundedQueue<int> zero(0);  // a capacity of 0 keeps one: the newest
  zero.push(1);
  zero.push(2);
  EXPECT_EQ(zero.size(), 1u);
  EXPECT_EQ(zero.front(), 2);
}

nlohmann::json parse(const std::string& s) { return nlohmann::json::parse(s); }

TEST(Foxglove, AdvertisesEveryChannelWithItsSchema) {
  const auto j = parse(foxglove_advertise());
  EXPECT_EQ(j["op"], "advertise");
  ASSERT_EQ(j["channels"].size(), foxglove_channels().size());
  for (const auto& c : j["channels"]) {
    EXPECT_EQ(c["encoding"], "json");
    EXPECT_NO_THROW(parse(c["schema"].get<std::string>())) << c["topic"];
  }
  const auto info = parse(foxglove_server_info("s1", "127.0.0.1:50051"));
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_TRUE(info["capabilities"].empty());
}

TEST(Foxglove, SubscribeAndUnsubscribe) {
  FoxgloveSubscriptions subs;
  EXPECT_TRUE(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":5},{"id":7,"channelId":1}]})", &subs).empty());
  ASSERT_EQ(subs.size(), 2u);
  EXPECT_EQ(subs.at(0), 5u);
  // A reused id, a second subscription of a channel, an unknown channel, bad fields: refused.
  EXPECT_EQ(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":[{"id":0,"channelId":2}]})", &subs).size(), 1u);
  EXPECT_EQ(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":5}]})", &subs).size(), 1u);
  EXPECT_EQ(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":[{"id":4,"channelId":99}]})", &subs).size(), 1u);
  EXPECT_EQ(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":2},{"id":1.5,"channelId":2},{"id":4294967296,"channelId":2},{"id":"a","channelId":2},7]})", &subs).size(), 5u);
  EXPECT_EQ(foxglove_apply_client_text(R"({"op":"subscribe","subscriptions":{}})", &subs).size(), 1u);
  EXPECT_EQ(subs.size(), 2u);
  EXPECT_TRUE(foxglove_apply_client_text(R"({"op":"unsubscribe","subscriptionIds":[0]})", &subs).empty());
  EXPECT_EQ(subs.size(), 1u);
  // Unsubscribing what is not there: a warning.
  const auto w = foxglove_apply_client_text(R"({"op":"unsubscribe","subscriptionIds":[0,"x"]})", &subs);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(parse(w[0])["level"], 1);
}

TEST(Foxglove, EveryOtherInputIsAnErrorStatus) {
  FoxgloveSubscriptions subs;
  for (const char* text : {"", "not json", "[1,2]", "{}", R"({"op":5})", R"({"op":"advertise","channels":[]})",
                           R"({"op":"getParameters","parameterNames":[]})", "{\"op\":\"x\xff\"}"}) {
    const auto replies = foxglove_apply_client_text(text, &subs);
    ASSERT_EQ(replies.size(), 1u) << text;
    const auto j = parse(replies[0]);
    EXPECT_EQ(j["op"], "status");
    EXPECT_EQ(j["level"], 2);
  }
  EXPECT_TRUE(subs.empty());
}

TEST(Foxglove, MessageDataFrame) {
  const std::string f = foxglove_message_data(0x01020304u, 0x1122334455667788ull, "{}");
  ASSERT_EQ(f.size(), 15u);
  EXPECT_EQ(f[0], 0x01);
  EXPECT_EQ(static_cast<unsigned char>(f[1]), 0x04);  // little-endian
  EXPECT_EQ(static_cast<unsigned char>(f[4]), 0x01);
  EXPECT_EQ(static_cast<unsigned char>(f[5]), 0x88);
  EXPECT_EQ(static_cast<unsigned char>(f[12]), 0x11);
  EXPECT_EQ(f.substr(13), "{}");
}

TEST(StatusJson, FlatFieldsAndNonFiniteAsNull) {
  v1::Status s;
  s.set_mode(v1::MODE_RUN);
  s.set_mission_id("m1");
  s.mutable_error()->set_cross_track_m(0.25);
  s.mutable_error()->set_heading_rad(std::numeric_limits<double>::quiet_NaN());
  s.mutable_timing()->set_cycle_p99_us(420);
  s.add_plan()->set_x_m(1.0);
  LinkState link;
  link.connected = true;
  const auto j = parse(page_status_message(s, link));
  EXPECT_EQ(j["type"], "status");
  EXPECT_EQ(j["status"]["mode"], "RUN");
  EXPECT_EQ(j["status"]["mission_id"], "m1");
  EXPECT_DOUBLE_EQ(j["status"]["cross_track_m"].get<double>(), 0.25);
  EXPECT_TRUE(j["status"]["heading_error_rad"].is_null());
  EXPECT_EQ(j["plan"].size(), 1u);
  EXPECT_TRUE(j["link"]["connected"].get<bool>());
  EXPECT_EQ(mode_name(static_cast<v1::Mode>(42)), "UNKNOWN");
  const auto payloads = foxglove_payloads(s, link, Footprint{}, 1500000000ull);
  const auto pose = parse(payloads.at(1));
  EXPECT_EQ(pose["timestamp"]["sec"], 1);
  EXPECT_EQ(pose["timestamp"]["nsec"], 500000000);
  const auto scene = parse(payloads.at(4));
  EXPECT_DOUBLE_EQ(scene["entities"][0]["cubes"][0]["size"]["x"].get<double>(), 3.7);
  EXPECT_TRUE(std::isfinite(parse(payloads.at(5))["cross_track_m"].get<double>()));
}

}  // namespace
}  // namespace skid::view
