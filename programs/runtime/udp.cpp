#include "runtime/udp.hpp"

#include <sys/socket.h>
#include <time.h>

#include <boost/asio/ip/address.hpp>
#include <cerrno>
#include <cstring>

namespace skid {

namespace asio = boost::asio;
using asio::ip::udp;

namespace {
int64_t read_ns(clockid_t c) {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
}  // namespace

ClockOffset sample_clock_offset() {
  const int64_t a = read_ns(CLOCK_MONOTONIC);
  const int64_t r = read_ns(CLOCK_REALTIME);
  const int64_t b = read_ns(CLOCK_MONOTONIC);
  return clock_offset_from(a, r, b);
}

long UdpEndpoint::receive(int64_t* rx_ns, const ClockOffset& offset) {
  iovec iov{buf_.data(), buf_.size()};
  msghdr msg{};
  msg.msg_name = from_.data();
  msg.msg_namelen = static_cast<socklen_t>(from_.capacity());
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control_;
  msg.msg_controllen = sizeof control_;
  const ssize_t len = ::recvmsg(socket_.native_handle(), &msg, MSG_DONTWAIT);
  if (len < 0) return -1;
  from_.resize(msg.msg_namelen);
  bool stamped = false;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
      const int64_t real = static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
      *rx_ns = realtime_to_monotonic_ns(real, offset, rt::now_ns());
      stamped = true;
    } else if (c->cmsg_type == SO_RXQ_OVFL) {
      uint32_t drops;
      std::memcpy(&drops, CMSG_DATA(c), sizeof drops);
      kernel_dropped_ = drops;  // cumulative for the socket
    }
  }
  if (!stamped) {
    *rx_ns = rt::now_ns();
    ++untimestamped_;
  }
  return static_cast<long>(len);
}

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
                       const std::vector<std::string>& allowed, std::string* error,
                       int receive_buffer_bytes) {
  udp::endpoint ep;
  if (!make_endpoint(address, port, &ep, error)) return false;
  allowed_.clear();
  for (const auto& s : allowed) {
    AllowedSender a;
    if (!parse_allowed_sender(s, &a)) {
      if (error) *error = "allowed sender '" + s + "' is not " + kAllowedSenderRule;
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
  const int fd = socket_.native_handle();
  const int on = 1;
  const auto fail = [&](const char* what) {
    if (error) *error = std::string("UDP ") + address + ":" + std::to_string(port) + ": " + what + ": " +
                        std::strerror(errno);
    return false;
  };
  // Kernel receive times and drop counts: freshness is judged from when a datagram arrived, not
  // from when a late cycle got to read it (docs/daemon.md, "Sockets and clocks").
  if (::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) != 0) return fail("SO_TIMESTAMPNS");
  if (::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof on) != 0) return fail("SO_RXQ_OVFL");
  if (receive_buffer_bytes > 0 &&
      ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof receive_buffer_bytes) != 0)
    return fail("SO_RCVBUF");
  socklen_t sl = sizeof rcvbuf_granted_;
  if (::getsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf_granted_, &sl) != 0) return fail("SO_RCVBUF");
  return true;
}

uint16_t UdpEndpoint::local_port() const {
  boost::system::error_code ec;
  const auto ep = socket_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

bool UdpEndpoint::allowed(const udp::endpoint& from) const {
  if (allowed_.empty()) return true;
  const asio::ip::address a = from.address();
  if (a.is_v4()) return sender_allowed(allowed_, false, a.to_v4().to_bytes().data(), from.port());
  return sender_allowed(allowed_, true, a.to_v6().to_bytes().data(), from.port());
}

bool UdpEndpoint::send_to(const void* data, std::size_t size, const udp::endpoint& to) {
  boost::system::error_code ec;
  socket_.send_to(asio::buffer(data, size), to, 0, ec);
  if (ec) {
    ++send_errors_;  // e.g. EACCES, ENETUNREACH: counted, K in a row is a fault (control_loop.hpp)
    last_send_errno_ = ec.value();
    return false;
  }
  return true;
}

}  // namespace skid
