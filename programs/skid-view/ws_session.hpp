// One WebSocket client (the page's /ws or a Foxglove client; docs/view.md): the handshake with an
// optional subprotocol, a read loop with a size limit, and a bounded outgoing queue that drops
// its oldest frame when the client reads slower than skid-view sends. Everything runs on the one
// io thread, so a session never blocks another; a client that stops reading or vanishes is
// closed by the WebSocket keep-alive timeout.
#pragma once
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "skid-view/bounded_queue.hpp"

namespace skid::view {

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  using Stream = boost::beast::websocket::stream<boost::beast::tcp_stream>;
  using Request = boost::beast::http::request<boost::beast::http::string_body>;

  struct Limits {
    std::size_t queue_frames = 32;
    std::size_t read_message_max_bytes = 4096;
    double idle_timeout_s = 20.0;
    // The kernel's send buffer for this client (SO_SNDBUF; Linux doubles it). Its default grows
    // to 4 MiB, 20 s of a page's frames at 50 Hz: a client that reads slowly would be shown
    // statuses that old before the queue dropped any. Capped, the queue's drop-oldest is what
    // bounds how old a slow client's frames are (docs/view.md, "Bad input").
    int send_buffer_bytes = 65536;
  };

  WsSession(boost::beast::tcp_stream&& stream, Limits limits);
  virtual ~WsSession() = default;

  // Completes the handshake for `request` (answering `subprotocol` when non-empty), then
  // on_open() and the read loop.
  void accept(Request request, std::string subprotocol);

  void send(std::shared_ptr<const std::string> frame, bool binary);
  void send_text(std::string text) { send(std::make_shared<const std::string>(std::move(text)), false); }
  bool is_open() const { return open_; }
  std::uint64_t dropped_frames() const { return queue_.dropped(); }
  // Closes with a normal close frame (the write queue discarded).
  void close();

 protected:
  virtual void on_open() {}
  virtual void on_message(const std::string& data, bool text) { (void)data, (void)text; }
  virtual void on_closed() {}

 private:
  struct Frame {
    std::shared_ptr<const std::string> data;
    bool binary;
  };
  void read();
  void write();
  void closed();

  Stream ws_;
  Limits limits_;
  boost::beast::flat_buffer buffer_;
  BoundedQueue<Frame> queue_;
  Frame writing_frame_;
  bool writing_ = false;
  bool open_ = false;
  bool ended_ = false;
};

}  // namespace skid::view
