#include "skid-view/foxglove_session.hpp"

#include <memory>

#include "skid-view/view_hub.hpp"
#include "skid-view/watch_client.hpp"

namespace skid::view {

void FoxgloveSession::on_open() {
  send_text(foxglove_server_info(std::to_string(unix_ms_now()), hub_.daemon()));
  send_text(foxglove_advertise());
}

void FoxgloveSession::on_message(const std::string& data, bool text) {
  if (!text) {
    send_text(foxglove_status(2, "binary client messages are not supported by skid-view (no clientPublish); ignored"));
    return;
  }
  for (auto& reply : foxglove_apply_client_text(data, &subscriptions_)) send_text(std::move(reply));
}

void FoxgloveSession::publish(const FoxglovePayloads& payloads, std::uint64_t timestamp_ns) {
  for (const auto& [subscription, channel] : subscriptions_) {
    const auto it = payloads.find(channel);
    if (it == payloads.end()) continue;
    send(std::make_shared<const std::string>(foxglove_message_data(subscription, timestamp_ns, it->second)), true);
  }
}

void FoxgloveSession::on_closed() { hub_.remove(this); }

}  // namespace skid::view
