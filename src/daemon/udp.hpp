// Non-blocking UDP endpoint on Boost.Asio for the real-time loop: drain() reads every queued
// datagram (bounded per call) into a fixed buffer without allocating; datagrams from senders not
// in the allow-list are dropped and counted before anyone looks at their bytes.
#pragma once
#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "rt.hpp"

namespace skid {

class UdpEndpoint {
 public:
  static constexpr std::size_t kMaxDatagram = 1500;

  explicit UdpEndpoint(boost::asio::io_context& io) : socket_(io) {}
  // Binds address:port (port 0: any free port). `allowed` are IPv4/IPv6 literals; empty = any.
  bool open(const std::string& address, uint16_t port, const std::vector<std::string>& allowed,
            std::string* error);
  uint16_t local_port() const;

  // Calls f(const uint8_t* data, size_t size, int64_t rx_ns, const udp::endpoint& from) for
  // each datagram from an allowed sender, at most max_packets per call. Returns the count read.
  template <typename F>
  int drain(F&& f, int max_packets = 512) {
    int n = 0;
    boost::system::error_code ec;
    for (; n < max_packets; ++n) {
      const std::size_t len = socket_.receive_from(boost::asio::buffer(buf_), from_, 0, ec);
      if (ec) break;  // would_block: the socket is empty
      const int64_t rx = rt::now_ns();
      ++datagrams_;
      if (!allowed(from_.address())) {
        ++foreign_;
        continue;
      }
      f(buf_.data(), len, rx, from_);
    }
    return n;
  }

  bool send_to(const void* data, std::size_t size, const boost::asio::ip::udp::endpoint& to);
  long datagrams() const { return datagrams_; }        // everything read
  long foreign_dropped() const { return foreign_; }    // from senders not allowed
  long send_errors() const { return send_errors_; }

  // Resolves "a.b.c.d" + port (no DNS: the real-time process must not block on a resolver).
  static bool make_endpoint(const std::string& address, uint16_t port,
                            boost::asio::ip::udp::endpoint* ep, std::string* error);

 private:
  bool allowed(const boost::asio::ip::address& a) const;
  boost::asio::ip::udp::socket socket_;
  std::array<uint8_t, kMaxDatagram> buf_{};
  boost::asio::ip::udp::endpoint from_;
  std::vector<boost::asio::ip::address> allowed_;
  long datagrams_ = 0, foreign_ = 0, send_errors_ = 0;
};

}  // namespace skid
