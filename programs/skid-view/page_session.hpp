// A browser on the page's WebSocket /ws (docs/view.md, "The page"): at connect the footprint,
// the trails so far and the latest status; then every status as JSON. What the browser sends is
// read (so that close frames and pings work) and ignored.
#pragma once
#include "skid-view/ws_session.hpp"

namespace skid::view {

class ViewHub;

class PageSession : public WsSession {
 public:
  PageSession(boost::beast::tcp_stream&& stream, Limits limits, ViewHub& hub)
      : WsSession(std::move(stream), limits), hub_(hub) {}

 protected:
  void on_open() override;
  void on_closed() override;

 private:
  ViewHub& hub_;
};

}  // namespace skid::view
