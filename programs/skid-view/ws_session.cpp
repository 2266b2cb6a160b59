#include "skid-view/ws_session.hpp"

#include <chrono>

namespace skid::view {

namespace beast = boost::beast;
namespace websocket = beast::websocket;

WsSession::WsSession(beast::tcp_stream&& stream, Limits limits)
    : ws_(std::move(stream)), limits_(limits), queue_(limits.queue_frames) {}

void WsSession::accept(Request request, std::string subprotocol) {
  // The WebSocket's own timeouts replace the TCP stream's (which would end an idle stream).
  beast::get_lowest_layer(ws_).expires_never();
  websocket::stream_base::timeout timeout = websocket::stream_base::timeout::suggested(beast::role_type::server);
  timeout.idle_timeout = std::chrono::milliseconds(static_cast<long>(limits_.idle_timeout_s * 1000));
  timeout.keep_alive_pings = true;
  ws_.set_option(timeout);
  ws_.set_option(websocket::stream_base::decorator([subprotocol](websocket::response_type& res) {
    res.set(beast::http::field::server, "skid-view");
    if (!subprotocol.empty()) res.set(beast::http::field::sec_websocket_protocol, subprotocol);
  }));
  ws_.read_message_max(limits_.read_message_max_bytes);
  boost::system::error_code ignored;  // a refused size leaves the default: still a working client
  beast::get_lowest_layer(ws_).socket().set_option(
      boost::asio::socket_base::send_buffer_size(limits_.send_buffer_bytes), ignored);
  auto self = shared_from_this();
  auto req = std::make_shared<Request>(std::move(request));
  ws_.async_accept(*req, [self, req](beast::error_code ec) {
    if (ec) {
      self->closed();
      return;
    }
    self->open_ = true;
    self->on_open();
    self->read();
  });
}

void WsSession::read() {
  auto self = shared_from_this();
  ws_.async_read(buffer_, [self](beast::error_code ec, std::size_t) {
    if (ec) {  // closed by the client, a timeout, a message over the limit, a protocol error
      self->closed();
      return;
    }
    const std::string data = beast::buffers_to_string(self->buffer_.data());
    self->buffer_.consume(self->buffer_.size());
    self->on_message(data, self->ws_.got_text());
    if (self->open_) self->read();
  });
}

void WsSession::send(std::shared_ptr<const std::string> frame, bool binary) {
  if (!open_) return;
  queue_.push(Frame{std::move(frame), binary});
  if (!writing_) write();
}

void WsSession::write() {
  if (queue_.empty() || !open_) {
    writing_ = false;
    return;
  }
  writing_ = true;
  // The frame being written leaves the queue, so that dropping the oldest never touches it.
  writing_frame_ = std::move(queue_.front());
  queue_.pop();
  ws_.binary(writing_frame_.binary);
  auto self = shared_from_this();
  ws_.async_write(boost::asio::buffer(*writing_frame_.data), [self](beast::error_code ec, std::size_t) {
    self->writing_frame_.data.reset();
    if (ec) {
      self->writing_ = false;
      self->closed();
      return;
    }
    self->write();
  });
}

void WsSession::close() {
  if (!open_) return;
  open_ = false;
  queue_.clear();
  auto self = shared_from_this();
  ws_.async_close(websocket::close_code::normal, [self](beast::error_code) { self->closed(); });
}

void WsSession::closed() {
  open_ = false;
  queue_.clear();
  if (ended_) return;
  ended_ = true;
  on_closed();
}

}  // namespace skid::view
