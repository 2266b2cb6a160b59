#include "skid-view/http_server.hpp"

#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <optional>

#include "skid-view/foxglove_protocol.hpp"
#include "skid-view/foxglove_session.hpp"
#include "skid-view/page_assets.hpp"
#include "skid-view/page_session.hpp"
#include "skid-view/view_hub.hpp"

namespace skid::view {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

namespace {

constexpr std::size_t kHeaderLimitBytes = 8192;
constexpr std::size_t kBodyLimitBytes = 4096;
constexpr auto kReadTimeout = std::chrono::seconds(15);

// True when the comma-separated Sec-WebSocket-Protocol list names `wanted`.
bool offers_subprotocol(beast::string_view list, beast::string_view wanted) {
  std::size_t start = 0;
  while (start <= list.size()) {
    std::size_t end = list.find(',', start);
    if (end == beast::string_view::npos) end = list.size();
    beast::string_view token = list.substr(start, end - start);
    while (!token.empty() && (token.front() == ' ' || token.front() == '\t')) token.remove_prefix(1);
    while (!token.empty() && (token.back() == ' ' || token.back() == '\t')) token.remove_suffix(1);
    if (token == wanted) return true;
    start = end + 1;
  }
  return false;
}

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, ServerKind kind, ViewHub& hub)
      : stream_(std::move(socket)), kind_(kind), hub_(hub) {}

  void start() { read(); }

 private:
  using Response = http::response<http::string_body>;

  void read() {
    parser_.emplace();
    parser_->header_limit(kHeaderLimitBytes);
    parser_->body_limit(kBodyLimitBytes);
    stream_.expires_after(kReadTimeout);
    auto self = shared_from_this();
    http::async_read(stream_, buffer_, *parser_, [self](beast::error_code ec, std::size_t) {
      self->on_read(ec);
    });
  }

  void on_read(beast::error_code ec) {
    if (ec == http::error::end_of_stream) {
      shutdown();
      return;
    }
    if (ec) {
      // A parse error (malformed, oversized) is answered; a timeout or a reset just closes.
      if (ec.category() == http::make_error_code(http::error::bad_target).category()) {
        send(text_response(http::status::bad_request, 11, false, "bad request: " + ec.message() + "\n"), true);
      } else {
        shutdown();
      }
      return;
    }
    http::request<http::string_body> req = parser_->release();
    if (websocket::is_upgrade(req)) {
      upgrade(std::move(req));
      return;
    }
    if (kind_ == ServerKind::kFoxglove) {
      auto res = text_response(http::status::upgrade_required, req.version(), false,
                               "this is skid-view's Foxglove WebSocket port (subprotocol "
                               "foxglove.websocket.v1); the page is on the --listen port\n");
      res.set(http::field::upgrade, "websocket");
      send(std::move(res), true);
      return;
    }
    serve(std::move(req));
  }

  static Response text_response(http::status status, unsigned version, bool keep_alive, std::string body,
                                beast::string_view type = "text/plain; charset=utf-8") {
    Response res{status, version};
    res.set(http::field::server, "skid-view");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-store");
    res.keep_alive(keep_alive);
    res.body() = std::move(body);
    res.prepare_payload();
    return res;
  }

  void serve(http::request<http::string_body> req) {
    const bool keep = req.keep_alive();
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      auto res = text_response(http::status::method_not_allowed, req.version(), keep, "only GET and HEAD\n");
      res.set(http::field::allow, "GET, HEAD");
      send(std::move(res), !keep);
      return;
    }
    beast::string_view target = req.target();
    const std::size_t query = target.find('?');
    if (query != beast::string_view::npos) target = target.substr(0, query);
    Response res;
    if (target == "/status.json") {
      res = text_response(http::status::ok, req.version(), keep, hub_.status_document() + "\n", "application/json");
    } else if (const PageAsset* asset = find_page_asset(std::string_view(target.data(), target.size()))) {
      res = text_response(http::status::ok, req.version(), keep, std::string(asset->body),
                          beast::string_view(asset->content_type.data(), asset->content_type.size()));
      // The page's own files only: no script or connection elsewhere (docs/view.md, "Offline").
      res.set("Content-Security-Policy",
              "default-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data:; connect-src 'self' ws: wss:");
      res.set("X-Content-Type-Options", "nosniff");
    } else if (target == "/ws") {
      res = text_response(http::status::bad_request, req.version(), keep, "/ws is a WebSocket\n");
    } else {
      res = text_response(http::status::not_found, req.version(), keep, "not found\n");
    }
    if (req.method() == http::verb::head) {
      const auto length = res.body().size();
      res.body().clear();
      res.content_length(length);
    }
    send(std::move(res), !keep);
  }

  void upgrade(http::request<http::string_body> req) {
    WsSession::Limits limits;
    if (kind_ == ServerKind::kPage) {
      beast::string_view target = req.target();
      const std::size_t query = target.find('?');
      if (query != beast::string_view::npos) target = target.substr(0, query);
      if (target != "/ws") {
        send(text_response(http::status::not_found, req.version(), false, "the WebSocket is /ws\n"), true);
        return;
      }
      if (!hub_.accepts_page()) {
        send(text_response(http::status::service_unavailable, req.version(), false, "too many pages\n"), true);
        return;
      }
      stream_.expires_never();
      auto session = std::make_shared<PageSession>(std::move(stream_), limits, hub_);
      hub_.add(session);
      session->accept(std::move(req), "");
      return;
    }
    if (!offers_subprotocol(req[http::field::sec_websocket_protocol], kFoxgloveSubprotocol)) {
      send(text_response(http::status::bad_request, req.version(), false,
                         "needs the WebSocket subprotocol foxglove.websocket.v1\n"), true);
      return;
    }
    if (!hub_.accepts_foxglove()) {
      send(text_response(http::status::service_unavailable, req.version(), false, "too many Foxglove clients\n"), true);
      return;
    }
    limits.read_message_max_bytes = 65536;
    limits.queue_frames = 64;  // five channels: about a dozen statuses of each
    stream_.expires_never();
    auto session = std::make_shared<FoxgloveSession>(std::move(stream_), limits, hub_);
    hub_.add(session);
    session->accept(std::move(req), kFoxgloveSubprotocol);
  }

  void send(Response res, bool close) {
    auto self = shared_from_this();
    auto message = std::make_shared<Response>(std::move(res));
    stream_.expires_after(kReadTimeout);
    http::async_write(stream_, *message, [self, message, close](beast::error_code ec, std::size_t) {
      if (ec || close) {
        self->shutdown();
        return;
      }
      self->read();
    });
  }

  void shutdown() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    stream_.close();
  }

  beast::tcp_stream stream_;
  ServerKind kind_;
  ViewHub& hub_;
  beast::flat_buffer buffer_{kHeaderLimitBytes + kBodyLimitBytes};
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace

HttpListener::HttpListener(asio::io_context& io, const tcp::endpoint& endpoint, ServerKind kind, ViewHub& hub)
    : io_(io), acceptor_(io), retry_(io), kind_(kind), hub_(hub) {
  acceptor_.open(endpoint.protocol());
  // SO_REUSEADDR: a restarted skid-view binds its port while old connections are in TIME_WAIT.
  acceptor_.set_option(asio::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(asio::socket_base::max_listen_connections);
}

void HttpListener::start() { accept(); }

void HttpListener::stop() {
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  retry_.cancel();
}

void HttpListener::accept() {
  auto self = shared_from_this();
  acceptor_.async_accept(io_, [self](boost::system::error_code ec, tcp::socket socket) {
    if (ec == asio::error::operation_aborted) return;  // stop()
    if (!ec) {
      std::make_shared<HttpSession>(std::move(socket), self->kind_, self->hub_)->start();
      self->accept();
      return;
    }
    // An accept error (too many open files): that connection is lost; the listener tries again
    // after a pause instead of spinning.
    self->retry_.expires_after(std::chrono::milliseconds(100));
    self->retry_.async_wait([self](boost::system::error_code wait_ec) {
      if (!wait_ec && self->acceptor_.is_open()) self->accept();
    });
  });
}

}  // namespace skid::view
