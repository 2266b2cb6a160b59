// A capture file as `tcpdump -i lo -w` writes it (Ethernet/IPv4/UDP frames, nanosecond time
// stamps), written with libpcap's pcap_dump: the input the replay and identification tests read.
#pragma once
#include <pcap/pcap.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace skid::testing {

// Ethernet + IPv4 + UDP (to 127.0.0.1:dst_port, from src_ip:49152) around a payload.
inline std::vector<uint8_t> udp_frame(uint32_t src_ip, uint16_t dst_port, const uint8_t* data,
                                      std::size_t n) {
  std::vector<uint8_t> f(14 + 20 + 8 + n, 0);
  f[12] = 0x08;  // ethertype IPv4
  uint8_t* ip = f.data() + 14;
  ip[0] = 0x45;
  const std::size_t total = 20 + 8 + n;
  ip[2] = static_cast<uint8_t>(total >> 8);
  ip[3] = static_cast<uint8_t>(total);
  ip[6] = 0x40;  // don't fragment
  ip[8] = 64;
  ip[9] = 17;  // UDP
  for (int i = 0; i < 4; ++i) ip[12 + i] = static_cast<uint8_t>(src_ip >> (24 - 8 * i));
  const uint32_t dst = 0x7F000001;
  for (int i = 0; i < 4; ++i) ip[16 + i] = static_cast<uint8_t>(dst >> (24 - 8 * i));
  uint8_t* udp = ip + 20;
  udp[0] = 0xC0;
  udp[1] = 0x00;
  udp[2] = static_cast<uint8_t>(dst_port >> 8);
  udp[3] = static_cast<uint8_t>(dst_port);
  udp[4] = static_cast<uint8_t>((8 + n) >> 8);
  udp[5] = static_cast<uint8_t>(8 + n);
  std::memcpy(udp + 8, data, n);
  return f;
}

class PcapWriter {
 public:
  explicit PcapWriter(const std::string& path, int linktype = DLT_EN10MB) {
    dead_ = pcap_open_dead_with_tstamp_precision(linktype, 65535, PCAP_TSTAMP_PRECISION_NANO);
    dump_ = pcap_dump_open(dead_, path.c_str());
  }
  ~PcapWriter() { close(); }
  PcapWriter(const PcapWriter&) = delete;
  PcapWriter& operator=(const PcapWriter&) = delete;
  bool ok() const { return dump_ != nullptr; }
  // t_s after the capture's base time (1.7e9 s, a plausible wall clock).
  void add(double t_s, uint32_t src_ip, uint16_t port, const uint8_t* data, std::size_t n) {
    add_raw(t_s, udp_frame(src_ip, port, data, n));
  }
  void add_raw(double t_s, const std::vector<uint8_t>& f) {
    add_raw_ns(static_cast<int64_t>(t_s * 1e9), f, f.size());
  }
  // At `ns` after the base time; only the first `caplen` bytes stored (as a snaplen cuts them).
  void add_raw_ns(int64_t ns_after_base, const std::vector<uint8_t>& f, std::size_t caplen) {
    pcap_pkthdr h{};
    const int64_t ns = 1700000000LL * 1000000000LL + ns_after_base;
    h.ts.tv_sec = ns / 1000000000LL;
    h.ts.tv_usec = ns % 1000000000LL;  // nanoseconds with this precision
    h.len = static_cast<bpf_u_int32>(f.size());
    h.caplen = static_cast<bpf_u_int32>(caplen < f.size() ? caplen : f.size());
    pcap_dump(reinterpret_cast<u_char*>(dump_), &h, f.data());
  }
  void close() {
    if (dump_) pcap_dump_close(dump_);
    if (dead_) pcap_close(dead_);
    dump_ = nullptr;
    dead_ = nullptr;
  }

 private:
  pcap_t* dead_ = nullptr;
  pcap_dumper_t* dump_ = nullptr;
};

}  // namespace skid::testing
