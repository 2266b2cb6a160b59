// Offline replay of a packet capture (libpcap / tcpdump -w): UDP over IPv4 on loopback, Ethernet,
// raw IP or Linux cooked captures. The daemon's intake, estimator and controller run in packet
// time at the control rate, exactly as in skid-nmpcd, so a field recording can be re-run
// deterministically.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "core.hpp"
#include "skid/config.hpp"
#include "skid/protocol.hpp"

namespace skid {

struct ReplayOptions {
  double print_every_s = 0.0;  // > 0: print a command line to `out` every this many seconds
  std::FILE* out = nullptr;
  std::FILE* commands_csv = nullptr;  // every replayed command
  double max_duration_s = 0.0;        // 0: the whole capture
};

struct ReplayResult {
  std::string error;  // non-empty: the file could not be read
  long frames = 0;            // pcap records
  long udp_packets = 0;       // UDP/IPv4 datagrams decoded from them
  long not_udp = 0;           // other frames (ARP, TCP, IPv6, fragments, truncated)
  long other_ports = 0;       // UDP to ports that are none of the three streams
  long foreign = 0;           // from senders not in daemon.allowed_senders (input streams)
  protocol::RejectCounters pose, wheel, recorded_commands;
  long recorded_run = 0, recorded_stop = 0, recorded_hold = 0;
  long cycles = 0, run_cycles = 0;
  long fallbacks = 0;
  double duration_s = 0.0;  // packet time covered
  std::vector<ModeChange> mode_changes;
  CoreCounters counters;
  WheelSpeeds last_command = WheelSpeeds::Zero();
  State final_state = State::kWaitData;
};

ReplayResult replay_pcap(const std::string& path, const SkidConfig& config,
                         const ReplayOptions& options);

}  // namespace skid
