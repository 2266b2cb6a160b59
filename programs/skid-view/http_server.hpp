// The two listening sockets of skid-view (docs/view.md): the page's HTTP server (GET / and its
// files, GET /status.json, the WebSocket /ws) and the Foxglove WebSocket server. Each connection
// gets one HttpSession on the io thread; every bad input has an answer: a malformed or oversized
// request 400 (then the connection closes), an unknown path 404, another method 405, a request
// that does not arrive within the read timeout a closed connection, too many clients 503, on the
// Foxglove port a plain HTTP request 426 and a handshake without the subprotocol 400.
#pragma once
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <memory>
#include <string>

namespace skid::view {

class ViewHub;

enum class ServerKind { kPage, kFoxglove };

class HttpListener : public std::enable_shared_from_this<HttpListener> {
 public:
  // Binds `endpoint` (throws boost::system::system_error naming the failure).
  HttpListener(boost::asio::io_context& io, const boost::asio::ip::tcp::endpoint& endpoint,
               ServerKind kind, ViewHub& hub);
  void start();
  void stop();
  boost::asio::ip::tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }

 private:
  void accept();

  boost::asio::io_context& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer retry_;
  ServerKind kind_;
  ViewHub& hub_;
};

}  // namespace skid::view
