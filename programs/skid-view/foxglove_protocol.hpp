// The server side of the Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1, JSON
// encoding; docs/view.md, "Foxglove"): the channels skid-view advertises, serverInfo and
// advertise, the client's subscribe / unsubscribe, and binary message-data frames. No I/O here:
// the session (foxglove_session.hpp) sends what these functions return.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skid-view/footprint.hpp"
#include "skid-view/link_state.hpp"
#include "skid/operator/v1/operator.pb.h"

namespace skid::view {

constexpr const char* kFoxgloveSubprotocol = "foxglove.websocket.v1";

struct FoxgloveChannel {
  std::uint32_t id;
  const char* topic;
  const char* schema_name;
  const char* schema;  // JSON Schema text
};

// /skid/pose, /skid/reference (foxglove.PoseInFrame), /skid/plan (foxglove.PosesInFrame),
// /skid/footprint (foxglove.SceneUpdate) and /skid/status (skid.view.Status, plain numbers).
const std::vector<FoxgloveChannel>& foxglove_channels();

std::string foxglove_server_info(const std::string& session_id, const std::string& daemon);
std::string foxglove_advertise();
// A status message (op "status"; level 0 info, 1 warning, 2 error).
std::string foxglove_status(int level, const std::string& message);

// One client's subscriptions: subscription id -> channel id.
using FoxgloveSubscriptions = std::map<std::uint32_t, std::uint32_t>;

// Applies one text message of the client to `subscriptions`. Returns the status messages to send
// back: malformed JSON, an unknown or unsupported op, a bad field, a reused subscription id or an
// unknown channel each get one (level 2, the connection stays open); nothing for valid requests.
std::vector<std::string> foxglove_apply_client_text(const std::string& text,
                                                    FoxgloveSubscriptions* subscriptions);

// Opcode 1 message data: subscription id (u32 LE), timestamp (u64 LE, ns), payload.
std::string foxglove_message_data(std::uint32_t subscription_id, std::uint64_t timestamp_ns,
                                  const std::string& payload);

// One status's payload per channel id, JSON, stamped `timestamp_ns` (Unix time).
using FoxglovePayloads = std::map<std::uint32_t, std::string>;
FoxglovePayloads foxglove_payloads(const ::skid::operator_::v1::Status& status,
                                   const LinkState& link, const Footprint& footprint,
                                   std::uint64_t timestamp_ns);
// /skid/status alone, while the daemon is down (connected false).
FoxglovePayloads foxglove_link_payloads(const LinkState& link, std::uint64_t timestamp_ns);

}  // namespace skid::view
