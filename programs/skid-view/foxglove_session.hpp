// A Foxglove client (docs/view.md, "Foxglove"): serverInfo and advertise at connect, its
// subscribe / unsubscribe applied, message data for each status on the channels it subscribed.
// Anything else it sends gets a status message (level 2) and changes nothing.
#pragma once
#include <cstdint>

#include "skid-view/foxglove_protocol.hpp"
#include "skid-view/ws_session.hpp"

namespace skid::view {

class ViewHub;

class FoxgloveSession : public WsSession {
 public:
  FoxgloveSession(boost::beast::tcp_stream&& stream, Limits limits, ViewHub& hub)
      : WsSession(std::move(stream), limits), hub_(hub) {}

  // Sends this status's payloads on the subscribed channels.
  void publish(const FoxglovePayloads& payloads, std::uint64_t timestamp_ns);

 protected:
  void on_open() override;
  void on_message(const std::string& data, bool text) override;
  void on_closed() override;

 private:
  ViewHub& hub_;
  FoxgloveSubscriptions subscriptions_;
};

}  // namespace skid::view
