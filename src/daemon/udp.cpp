#include "udp.hpp"

#include <boost/asio/ip/address.hpp>

namespace skid {

namespace asio = boost::asio;
using asio::ip::udp;

bool UdpEndpoint::make_endpoint(const std::string& address, uint16_t port, udp::endpoint* ep,
                                std::string* error) {
  boost::system::error_code ec;
  const auto a = asio::ip::make_address(address, ec);
  if (ec) {
    if (error) *error = "'" + address + "' is not a numeric IP address";
    return false;
  }
  *ep = udp::endpoint(a, port);
  return true;
}

bool UdpEndpoint::open(const std::string& address, uint16_t port,
                       const std::vector<std::string>& allowed, std::string* error) {
  udp::endpoint ep;
  if (!make_endpoint(address, port, &ep, error)) return false;
  allowed_.clear();
  for (const auto& s : allowed) {
    boost::system::error_code ec;
    const auto a = asio::ip::make_address(s, ec);
    if (ec) {
      if (error) *error = "allowed sender '" + s + "' is not a numeric IP address";
      return false;
    }
    allowed_.push_back(a);
  }
  boost::system::error_code ec;
  // No SO_REUSEADDR: a second daemon on the same port must fail, not share the stream.
  socket_.open(ep.protocol(), ec);
  if (!ec) socket_.bind(ep, ec);
  if (!ec) socket_.non_blocking(true, ec);
  if (ec) {
    if (error) *error = "cannot bind UDP " + address + ":" + std::to_string(port) + ": " + ec.message();
    return false;
  }
  return true;
}

uint16_t UdpEndpoint::local_port() const {
  boost::system::error_code ec;
  const auto ep = socket_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

bool UdpEndpoint::allowed(const asio::ip::address& a) const {
  if (allowed_.empty()) return true;
  for (const auto& b : allowed_)
    if (a == b) return true;
  return false;
}

bool UdpEndpoint::send_to(const void* data, std::size_t size, const udp::endpoint& to) {
  boost::system::error_code ec;
  socket_.send_to(asio::buffer(data, size), to, 0, ec);
  if (ec) {
    ++send_errors_;  // e.g. ECONNREFUSED on loopback when the peer is gone: not fatal
    return false;
  }
  return true;
}

}  // namespace skid
