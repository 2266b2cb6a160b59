#include "skid-view/foxglove_protocol.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "skid-view/status_json.hpp"

namespace skid::view {

namespace {

using nlohmann::json;

// JSON Schemas of the Foxglove message types skid-view sends (the fields it fills; Foxglove
// reads them by schema name, the schema is for other clients).
#define SKID_VEC3 R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})"
#define SKID_QUAT R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}})"
#define SKID_POSE R"({"type":"object","properties":{"position":)" SKID_VEC3 R"(,"orientation":)" SKID_QUAT R"(}})"
#define SKID_TIME R"({"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}})"

constexpr const char* kPoseInFrameSchema =
    R"({"title":"foxglove.PoseInFrame","type":"object","properties":{"timestamp":)" SKID_TIME
    R"(,"frame_id":{"type":"string"},"pose":)" SKID_POSE R"(}})";
constexpr const char* kPosesInFrameSchema =
    R"({"title":"foxglove.PosesInFrame","type":"object","properties":{"timestamp":)" SKID_TIME
    R"(,"frame_id":{"type":"string"},"poses":{"type":"array","items":)" SKID_POSE R"(}}})";
constexpr const char* kSceneUpdateSchema =
    R"({"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object"}},)"
    R"("entities":{"type":"array","items":{"type":"object","properties":{"timestamp":)" SKID_TIME
    R"(,"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":)" SKID_TIME
    R"(,"frame_locked":{"type":"boolean"},"metadata":{"type":"array","items":{"type":"object"}},)"
    R"("cubes":{"type":"array","items":{"type":"object","properties":{"pose":)" SKID_POSE
    R"(,"size":)" SKID_VEC3
    R"(,"color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}}}}},)"
    R"("arrows":{"type":"array"},"spheres":{"type":"array"},"cylinders":{"type":"array"},"lines":{"type":"array"},)"
    R"("triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"}}}}}})";
constexpr const char* kStatusSchema =
    R"({"title":"skid.view.Status","description":"the Status of skid-nmpcd, flat: docs/view.md, Foxglove","type":"object",)"
    R"("properties":{"connected":{"type":"boolean"},"mode":{"type":"string"},"mode_code":{"type":"integer"},)"
    R"("reason":{"type":"string"},"hold_reason":{"type":"string"},"mission_id":{"type":"string"},)"
    R"("daemon_time_s":{"type":"number"},"trajectory_time_s":{"type":"number"},"duration_s":{"type":"number"},"eta_s":{"type":"number"},)"
    R"("cross_track_m":{"type":"number"},"along_track_m":{"type":"number"},"heading_error_rad":{"type":"number"},)"
    R"("command_right_rad_s":{"type":"number"},"command_left_rad_s":{"type":"number"},)"
    R"("measured_right_rad_s":{"type":"number"},"measured_left_rad_s":{"type":"number"},)"
    R"("u_min_right_rad_s":{"type":"number"},"u_min_left_rad_s":{"type":"number"},)"
    R"("u_max_right_rad_s":{"type":"number"},"u_max_left_rad_s":{"type":"number"},)"
    R"("cycle_p99_us":{"type":"number"},"cycle_max_us":{"type":"number"},"overruns":{"type":"integer"},"cycles":{"type":"integer"}}})";
#undef SKID_VEC3
#undef SKID_QUAT
#undef SKID_POSE
#undef SKID_TIME

constexpr std::uint32_t kPose = 1, kReference = 2, kPlan = 3, kFootprint = 4, kStatus = 5;

json stamp(std::uint64_t ns) {
  return {{"sec", ns / 1000000000ull}, {"nsec", ns % 1000000000ull}};
}

double finite(double v) { return std::isfinite(v) ? v : 0.0; }

// A planar pose as a 3-D pose: z 0, the heading a rotation about z.
json pose3(double x_m, double y_m, double alpha_rad) {
  const double a = finite(alpha_rad);
  return {{"position", {{"x", finite(x_m)}, {"y", finite(y_m)}, {"z", 0.0}}},
          {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", std::sin(a / 2.0)}, {"w", std::cos(a / 2.0)}}}};
}

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

}  // namespace

const std::vector<FoxgloveChannel>& foxglove_channels() {
  static const std::vector<FoxgloveChannel> channels = {
      {kPose, "/skid/pose", "foxglove.PoseInFrame", kPoseInFrameSchema},
      {kReference, "/skid/reference", "foxglove.PoseInFrame", kPoseInFrameSchema},
      {kPlan, "/skid/plan", "foxglove.PosesInFrame", kPosesInFrameSchema},
      {kFootprint, "/skid/footprint", "foxglove.SceneUpdate", kSceneUpdateSchema},
      {kStatus, "/skid/status", "skid.view.Status", kStatusSchema},
  };
  return channels;
}

std::string foxglove_server_info(const std::string& session_id, const std::string& daemon) {
  return dump({{"op", "serverInfo"},
               {"name", "skid-view"},
               {"capabilities", json::array()},
               {"metadata", {{"daemon", daemon}}},
               {"sessionId", session_id}});
}

std::string foxglove_advertise() {
  json channels = json::array();
  for (const auto& c : foxglove_channels())
    channels.push_back({{"id", c.id}, {"topic", c.topic}, {"encoding", "json"},
                        {"schemaName", c.schema_name}, {"schema", c.schema},
                        {"schemaEncoding", "jsonschema"}});
  return dump({{"op", "advertise"}, {"channels", channels}});
}

std::string foxglove_status(int level, const std::string& message) {
  return dump({{"op", "status"}, {"level", level}, {"message", message}});
}

namespace {

bool as_u32(const json& j, std::uint32_t* out) {
  if (!j.is_number_integer()) return false;
  if (j.is_number_unsigned()) {
    const auto v = j.get<std::uint64_t>();
    if (v > std::numeric_limits<std::uint32_t>::max()) return false;
    *out = static_cast<std::uint32_t>(v);
    return true;
  }
  const auto v = j.get<std::int64_t>();
  if (v < 0 || v > static_cast<std::int64_t>(std::numeric_limits<std::uint32_t>::max())) return false;
  *out = static_cast<std::uint32_t>(v);
  return true;
}

bool known_channel(std::uint32_t id) {
  for (const auto& c : foxglove_channels())
    if (c.id == id) return true;
  return false;
}

}  // namespace

std::vector<std::string> foxglove_apply_client_text(const std::string& text,
                                                    FoxgloveSubscriptions* subscriptions) {
  std::vector<std::string> replies;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    replies.push_back(foxglove_status(2, "not a JSON object; ignored"));
    return replies;
  }
  const auto op = j.find("op");
  if (op == j.end() || !op->is_string()) {
    replies.push_back(foxglove_status(2, "no \"op\"; ignored"));
    return replies;
  }
  const std::string name = op->get<std::string>();
  if (name == "subscribe") {
    const auto subs = j.find("subscriptions");
    if (subs == j.end() || !subs->is_array()) {
      replies.push_back(foxglove_status(2, "subscribe: \"subscriptions\" must be an array"));
      return replies;
    }
    for (const auto& s : *subs) {
      std::uint32_t id = 0, channel = 0;
      if (!s.is_object() || !s.contains("id") || !s.contains("channelId") || !as_u32(s["id"], &id) ||
          !as_u32(s["channelId"], &channel)) {
        replies.push_back(foxglove_status(2, "subscribe: each subscription needs integer \"id\" and \"channelId\""));
        continue;
      }
      if (!known_channel(channel)) {
        replies.push_back(foxglove_status(2, "subscribe: unknown channel " + std::to_string(channel)));
        continue;
      }
      if (subscriptions->count(id) != 0) {
        replies.push_back(foxglove_status(2, "subscribe: subscription id " + std::to_string(id) + " is in use"));
        continue;
      }
      // The spec allows one subscription per channel and client: a second one is refused.
      bool taken = false;
      for (const auto& [sid, cid] : *subscriptions) taken = taken || cid == channel;
      if (taken) {
        replies.push_back(foxglove_status(2, "subscribe: channel " + std::to_string(channel) + " is already subscribed"));
        continue;
      }
      (*subscriptions)[id] = channel;
    }
    return replies;
  }
  if (name == "unsubscribe") {
    const auto ids = j.find("subscriptionIds");
    if (ids == j.end() || !ids->is_array()) {
      replies.push_back(foxglove_status(2, "unsubscribe: \"subscriptionIds\" must be an array"));
      return replies;
    }
    for (const auto& v : *ids) {
      std::uint32_t id = 0;
      if (!as_u32(v, &id) || subscriptions->erase(id) == 0)
        replies.push_back(foxglove_status(1, "unsubscribe: no subscription " + dump(v)));
    }
    return replies;
  }
  replies.push_back(foxglove_status(2, "op \"" + name + "\" is not supported by skid-view; ignored"));
  return replies;
}

std::string foxglove_message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                                  const std::string& payload) {
  std::string frame;
  frame.reserve(13 + payload.size());
  frame.push_back(static_cast<char>(0x01));
  for (int i = 0; i < 4; ++i) frame.push_back(static_cast<char>((subscription_id >> (8 * i)) & 0xff));
  for (int i = 0; i < 8; ++i) frame.push_back(static_cast<char>((timestamp_ns >> (8 * i)) & 0xff));
  frame += payload;
  return frame;
}

FoxglovePayloads foxglove_payloads(const ::skid::operator_::v1::Status& status, const LinkState& link,
                                   const Footprint& footprint, std::uint64_t timestamp_ns) {
  FoxglovePayloads out;
  const json ts = stamp(timestamp_ns);
  const auto& e = status.estimate();
  const auto& r = status.reference();
  out[kPose] = dump({{"timestamp", ts}, {"frame_id", "map"}, {"pose", pose3(e.x_m(), e.y_m(), e.alpha_rad())}});
  out[kReference] = dump({{"timestamp", ts}, {"frame_id", "map"}, {"pose", pose3(r.x_m(), r.y_m(), r.alpha_rad())}});
  json poses = json::array();
  for (const auto& p : status.plan()) poses.push_back(pose3(p.x_m(), p.y_m(), p.alpha_rad()));
  out[kPlan] = dump({{"timestamp", ts}, {"frame_id", "map"}, {"poses", poses}});
  const json cube = {{"pose", pose3(e.x_m(), e.y_m(), e.alpha_rad())},
                     {"size", {{"x", footprint.length_m}, {"y", footprint.width_m}, {"z", 0.5}}},
                     {"color", {{"r", 0.9}, {"g", 0.6}, {"b", 0.0}, {"a", 0.5}}}};
  const json entity = {{"timestamp", ts}, {"frame_id", "map"}, {"id", "platform"},
                       {"lifetime", {{"sec", 0}, {"nsec", 0}}}, {"frame_locked", false},
                       {"metadata", json::array()}, {"arrows", json::array()},
                       {"cubes", json::array({cube})}, {"spheres", json::array()},
                       {"cylinders", json::array()}, {"lines", json::array()},
                       {"triangles", json::array()}, {"texts", json::array()},
                       {"models", json::array()}};
  out[kFootprint] = dump({{"deletions", json::array()}, {"entities", json::array({entity})}});
  json fields = status_fields(status);
  fields["connected"] = link.connected;
  out[kStatus] = dump(fields);
  return out;
}

FoxglovePayloads foxglove_link_payloads(const LinkState& link, std::uint64_t timestamp_ns) {
  (void)timestamp_ns;
  FoxglovePayloads out;
  out[kStatus] = dump({{"connected", link.connected}, {"mode", "UNREACHABLE"},
                       {"daemon", link.daemon}, {"error", link.error},
                       {"since_unix_ms", link.since_unix_ms}});
  return out;
}

}  // namespace skid::view
