// Non-blocking UDP endpoint on Boost.Asio for the real-time loop: drain() reads every queued
// datagram (bounded per call) into a fixed buffer without allocating; datagrams from senders not
// in the allow-list are dropped and counted before anyone looks at their bytes. Each datagram's
// receive time is the kernel's (SO_TIMESTAMPNS), converted to CLOCK_MONOTONIC (docs/daemon.md,
// "Sockets and clocks"); the kernel's drop counter comes with it (SO_RXQ_OVFL).
#pragma once
#include <sys/socket.h>

#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/udp.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "runtime/rt.hpp"

namespace skid {

// CLOCK_REALTIME - CLOCK_MONOTONIC, sampled as mono, real, mono; `error_ns` bounds how far the
// true offset at the real read can be from `offset_ns` (half the sampling window).
struct ClockOffset {
  int64_t offset_ns = 0;
  int64_t error_ns = 0;
};
// From three reads in this order: monotonic, realtime, monotonic.
inline ClockOffset clock_offset_from(int64_t mono_before_ns, int64_t real_ns, int64_t mono_after_ns) {
  const int64_t mid = mono_before_ns + (mono_after_ns - mono_before_ns) / 2;
  return ClockOffset{real_ns - mid, (mono_after_ns - mono_before_ns + 1) / 2};
}
ClockOffset sample_clock_offset();
// A kernel CLOCK_REALTIME stamp on the monotonic clock, never later than `now_mono_ns` (a
// backward NTP step between the stamp and the offset sample would otherwise put it in the future).
inline int64_t realtime_to_monotonic_ns(int64_t real_ns, const ClockOffset& o, int64_t now_mono_ns) {
  const int64_t mono = real_ns - o.offset_ns;
  return mono < now_mono_ns ? mono : now_mono_ns;
}

class UdpEndpoint {
 public:
  static constexpr std::size_t kMaxDatagram = 1500;

  explicit UdpEndpoint(boost::asio::io_context& io) : socket_(io) {}
  // Binds address:port (port 0: any free port). `allowed`: AllowedSender entries (an address
  // with an optional source port, app_config.hpp); empty = any.
  // receive_buffer_bytes > 0 asks for that SO_RCVBUF (receive_buffer_granted() is what the
  // kernel gave: Linux doubles the request for its bookkeeping, capped by net.core.rmem_max).
  bool open(const std::string& address, uint16_t port, const std::vector<std::string>& allowed,
            std::string* error, int receive_buffer_bytes = 0);
  uint16_t local_port() const;
  int receive_buffer_granted() const { return rcvbuf_granted_; }

  // Calls f(const uint8_t* data, size_t size, int64_t rx_ns, const udp::endpoint& from) for
  // each datagram from an allowed sender, at most max_packets per call; rx_ns is the kernel's
  // receive time on the monotonic clock (rt::now_ns() when the kernel gave none). Returns the
  // count read.
  template <typename F>
  int drain(F&& f, int max_packets = 512) {
    int n = 0;
    const ClockOffset offset = sample_clock_offset();  // once per call: ~3 clock reads
    for (; n < max_packets; ++n) {
      int64_t rx = 0;
      const long len = receive(&rx, offset);
      if (len < 0) break;  // EAGAIN: the socket is empty
      ++datagrams_;
      if (!allowed(from_)) {
        ++foreign_;
        continue;
      }
      f(buf_.data(), static_cast<std::size_t>(len), rx, from_);
    }
    return n;
  }

  bool send_to(const void* data, std::size_t size, const boost::asio::ip::udp::endpoint& to);
  long datagrams() const { return datagrams_; }        // everything read
  long foreign_dropped() const { return foreign_; }    // from senders not allowed
  long send_errors() const { return send_errors_; }
  // Datagrams the kernel dropped because the receive buffer was full (SO_RXQ_OVFL, as of the
  // newest datagram read).
  long kernel_dropped() const { return kernel_dropped_; }
  long untimestamped() const { return untimestamped_; }  // datagrams without a kernel stamp
  int last_send_errno() const { return last_send_errno_; }  // errno of the newest failed send

  // Resolves "a.b.c.d" + port (no DNS: the real-time process must not block on a resolver).
  static bool make_endpoint(const std::string& address, uint16_t port,
                            boost::asio::ip::udp::endpoint* ep, std::string* error);

 private:
  bool allowed(const boost::asio::ip::udp::endpoint& from) const;
  // One recvmsg into buf_ / from_; the length, or -1 when nothing is queued (or on an error).
  long receive(int64_t* rx_ns, const ClockOffset& offset);
  boost::asio::ip::udp::socket socket_;
  std::array<uint8_t, kMaxDatagram> buf_{};
  boost::asio::ip::udp::endpoint from_;
  std::vector<AllowedSender> allowed_;
  long datagrams_ = 0, foreign_ = 0, send_errors_ = 0;
  int last_send_errno_ = 0;
  long kernel_dropped_ = 0, untimestamped_ = 0;
  int rcvbuf_granted_ = 0;
  alignas(struct cmsghdr) uint8_t control_[128] = {};
};

}  // namespace skid
