#include "skid-replay/replay.hpp"

#include "app_config/auth_key.hpp"

#include <fcntl.h>
#include <pcap/pcap.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <unordered_map>

#include "runtime/daemon_io.hpp"
#include "skid/check.hpp"
#include "skid/text_file.hpp"
#include "skid/reference.hpp"

namespace skid {

namespace {

uint16_t be16(const uint8_t* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }

struct Udp {
  uint32_t src_ip = 0;
  uint16_t src_port = 0, dst_port = 0;
  const uint8_t* data = nullptr;
  std::size_t size = 0;
};

// The link types extract_udp() reads.
bool supported_link_type(int linktype) {
  switch (linktype) {
    case DLT_EN10MB:
    case DLT_NULL:
    case DLT_LOOP:
    case DLT_RAW:
    case 228:  // LINKTYPE_IPV4
#if DLT_RAW != 12
    case 12:
#endif
    case 113:  // DLT_LINUX_SLL
    case 276:  // DLT_LINUX_SLL2
      return true;
    default:
      return false;
  }
}

// Finds the IPv4 packet inside a frame of the capture's link type, then the UDP payload.
bool extract_udp(int linktype, const uint8_t* f, std::size_t n, Udp* u) {
  std::size_t off = 0;
  switch (linktype) {
    case DLT_EN10MB: {
      if (n < 14) return false;
      uint16_t et = be16(f + 12);
      off = 14;
      while (et == 0x8100 || et == 0x88A8) {  // VLAN tags
        if (n < off + 4) return false;
        et = be16(f + off + 2);
        off += 4;
      }
      if (et != 0x0800) return false;
      break;
    }
    case DLT_NULL:
    case DLT_LOOP: {
      if (n < 4) return false;
      const uint32_t fam_le = f[0] | (f[1] << 8) | (f[2] << 16) | (static_cast<uint32_t>(f[3]) << 24);
      const uint32_t fam_be = (static_cast<uint32_t>(f[0]) << 24) | (f[1] << 16) | (f[2] << 8) | f[3];
      if (fam_le != 2 && fam_be != 2) return false;  // AF_INET
      off = 4;
      break;
    }
    case DLT_RAW:
    case 228:  // LINKTYPE_IPV4
#if DLT_RAW != 12
    case 12:
#endif
      off = 0;
      break;
    case 113:  // DLT_LINUX_SLL (tcpdump -i any)
      if (n < 16 || be16(f + 14) != 0x0800) return false;
      off = 16;
      break;
    case 276:  // DLT_LINUX_SLL2
      if (n < 20 || be16(f) != 0x0800) return false;
      off = 20;
      break;
    default:
      return false;
  }
  if (n < off + 20) return false;
  const uint8_t* ip = f + off;
  if ((ip[0] >> 4) != 4) return false;
  const std::size_t ihl = static_cast<std::size_t>(ip[0] & 0x0F) * 4;
  const std::size_t total = be16(ip + 2);
  if (ihl < 20 || total < ihl + 8 || n < off + total) return false;  // truncated (snaplen)
  const uint16_t frag = be16(ip + 6);
  if ((frag & 0x2000) || (frag & 0x1FFF)) return false;  // fragments: not ours (messages are small)
  if (ip[9] != 17) return false;
  const uint8_t* udp = ip + ihl;
  const std::size_t ulen = be16(udp + 4);
  if (ulen < 8 || ihl + ulen > total) return false;
  u->src_ip = (static_cast<uint32_t>(ip[12]) << 24) | (ip[13] << 16) | (ip[14] << 8) | ip[15];
  u->src_port = be16(udp);
  u->dst_port = be16(udp + 2);
  u->data = udp + 8;
  u->size = ulen - 8;
  return true;
}

// A command reduced to what is compared, and the input pair it was computed from as one key.
struct Cmd {
  protocol::CommandMode mode = protocol::CommandMode::kStop;
  double right_rad_s = 0.0, left_rad_s = 0.0;
};
uint64_t pair_key(uint32_t pose_seq, uint32_t wheel_seq) {
  return (static_cast<uint64_t>(pose_seq) << 32) | wheel_seq;
}

}  // namespace

ReplayResult replay_pcap(const std::string& path, const AppConfig& config,
                         const ReplayOptions& opt) {
  ReplayResult res;
  // Opened here, not by libpcap, to tell a file that cannot be read (66) from one that is no
  // capture (65).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  struct stat st;
  if (fd < 0 || ::fstat(fd, &st) != 0 || S_ISDIR(st.st_mode)) {
    res.error = printable_text(path) + ": " +
                (fd >= 0 ? std::string("is a directory") : std::strerror(errno));
    res.exit_code = kExitNoInput;
    if (fd >= 0) ::close(fd);
    return res;
  }
  std::FILE* file = ::fdopen(fd, "rb");
  char errbuf[PCAP_ERRBUF_SIZE] = {0};
  pcap_t* pc = file ? pcap_fopen_offline_with_tstamp_precision(file, PCAP_TSTAMP_PRECISION_NANO, errbuf)
                    : nullptr;
  if (!pc) {
    res.error = printable_text(path) + ": " + (file ? errbuf : std::strerror(errno));
    res.exit_code = file ? kExitDataErr : kExitNoInput;
    if (file) std::fclose(file);
    else ::close(fd);
    return res;
  }
  std::unique_ptr<pcap_t, void (*)(pcap_t*)> guard(pc, pcap_close);  // closes the file
  const int linktype = pcap_datalink(pc);
  res.link_type = linktype;
  res.link_type_supported = supported_link_type(linktype);

  std::string error;
  std::unique_ptr<Trajectory> traj = make_trajectory(config.trajectory, &error);
  if (!traj) {
    res.error = "trajectory.name: " + error;
    res.exit_code = kExitConfig;
    return res;
  }
  // The daemon's schedule (rescaled, ends retimed): the same one here.
  follow_reference(&traj, config.platform, config.ocp, config.trajectory);
  const DaemonParams& d = config.daemon;
  DaemonCore core(config.platform, config.ocp, config.solver, config.estimator, safety_params(config),
                  *traj);
  if (!core.ok(&error)) {
    res.error = "controller: " + error;
    res.exit_code = kExitConfig;
    return res;
  }
  // A capture of authenticated traffic is decoded with the daemon's key (daemon.auth).
  protocol::AuthKey key;
  if (!load_auth_key("daemon.auth.key_file", d.auth.key_file, &key, &error)) {
    res.error = error;
    res.exit_code = kExitConfig;
    return res;
  }
  PacketIntake intake(d, &core, key);
  // The daemon's allow-list rule (address and optional source port; the config is validated).
  std::vector<AllowedSender> allowed;
  for (const auto& s : d.allowed_senders) {
    AllowedSender a;
    if (parse_allowed_sender(s, &a)) allowed.push_back(a);
  }
  auto is_allowed = [&](uint32_t a, uint16_t port) {
    const uint8_t b[4] = {static_cast<uint8_t>(a >> 24), static_cast<uint8_t>(a >> 16),
                          static_cast<uint8_t>(a >> 8), static_cast<uint8_t>(a)};
    return sender_allowed(allowed, false, b, port);
  };

  // First replayed command per input pair; first recorded one per pair and how many share it, in
  // capture order. Matched at the end: a recorded command may precede or follow the replay cycle
  // of its inputs in packet time.
  std::unordered_map<uint64_t, Cmd> replayed_first;
  struct Recorded {
    Cmd first;
    double t = 0.0;  // packet time of the first
    long count = 0;
  };
  std::unordered_map<uint64_t, Recorded> recorded;
  std::vector<uint64_t> recorded_order;

  const double period_s = 1.0 / d.control_rate_hz;
  long k = 0;  // next cycle at k * period_s
  double print_next_s = 0.0;
  int64_t t0_ns = 0;  // packet time 0: the first frame's timestamp
  auto run_cycle = [&](double t) {
    const CycleResult r = core.cycle(t);
    ++res.cycles;
    if (r.state == State::kRun) ++res.run_cycles;
    if (r.fallback) ++res.fallbacks;
    res.last_command = r.command;
    const protocol::WheelCommandMessage m = make_command(
        r, static_cast<uint32_t>(res.cycles - 1), static_cast<uint64_t>(t0_ns + std::llround(t * 1e9)));
    replayed_first.emplace(pair_key(m.pose_sequence, m.wheel_sequence),
                           Cmd{m.mode, m.right_rad_s, m.left_rad_s});
    if (opt.commands) opt.commands->push_back(m);
    if (opt.commands_csv)
      std::fprintf(opt.commands_csv, "%.4f,%.4f,%s,%.6f,%.6f,%u,%u,%d\n", t, r.trajectory_time_s,
                   to_string(r.state), r.command(0), r.command(1), r.pose_seq, r.wheel_seq,
                   r.fallback ? 1 : 0);
    if (opt.out && opt.print_every_s > 0.0 && t >= print_next_s) {
      print_next_s += opt.print_every_s;
      std::fprintf(opt.out, "t %8.3f s  %-9s  right %.4f  left %.4f rad/s  (pose #%u, wheels #%u)%s\n", t,
                   to_string(r.state), r.command(0), r.command(1), r.pose_seq, r.wheel_seq,
                   r.fallback ? "  fallback" : "");
    }
    if (r.mode_changed && opt.out)
      std::fprintf(opt.out, "t %8.3f s  mode %s -> %s (%s)\n", t, to_string(r.change.from),
                   to_string(r.change.to), r.change.reason);
  };

  bool have_recorded = false;
  double last_recorded_s = 0.0;  // packet time of the newest recorded command
  pcap_pkthdr* h = nullptr;
  const u_char* frame = nullptr;
  bool first = true;
  double t = 0.0;
  // Packet time: ns since the first frame on a clock that never goes back and never jumps by
  // more than max_gap_s (ReplayOptions::max_gap_s).
  int64_t at_ns = 0, last_raw_ns = 0;
  const int64_t period_ns = std::llround(period_s * 1e9);
  const int64_t max_gap_ns = std::llround(std::min(opt.max_gap_s, 1e9) * 1e9);
  int rc;
  while ((rc = pcap_next_ex(pc, &h, &frame)) == 1) {
    ++res.frames;
    if (!res.link_type_supported) continue;  // counted only (replay_warnings)
    const int64_t ts_ns = static_cast<int64_t>(h->ts.tv_sec) * 1000000000LL + h->ts.tv_usec;  // ns precision
    if (first) {
      t0_ns = ts_ns;
      first = false;
    } else {
      const int64_t step_ns = ts_ns - last_raw_ns;
      if (step_ns < 0) {
        ++res.backwards_timestamps;
        res.max_backwards_s = std::max(res.max_backwards_s, -1e-9 * static_cast<double>(step_ns));
      } else if (step_ns > max_gap_ns) {
        ++res.reanchored_gaps;
        res.skipped_gap_s += 1e-9 * static_cast<double>(step_ns - period_ns);
        at_ns += period_ns;
      } else {
        at_ns += step_ns;
      }
    }
    last_raw_ns = ts_ns;
    t = 1e-9 * static_cast<double>(at_ns);
    const int64_t rx_ns = t0_ns + at_ns;
    if (opt.max_duration_s > 0.0 && t > opt.max_duration_s) break;
    // The control cycles that happened before this packet arrived.
    while (static_cast<double>(k) * period_s < t) run_cycle(static_cast<double>(k++) * period_s);

    Udp u;
    if (!extract_udp(linktype, frame, h->caplen, &u)) {
      if (h->caplen < h->len) ++res.snaplen_truncated;  // the datagram's end was not captured
      else ++res.not_udp;
      continue;
    }
    ++res.udp_packets;
    const bool to_pose = u.dst_port == d.pose_port, to_wheel = u.dst_port == d.wheel_port;
    if (to_pose || to_wheel) {
      if (!is_allowed(u.src_ip, u.src_port)) {
        ++res.foreign;
        (to_pose ? intake.pose_counts() : intake.wheel_counts()).add(protocol::RejectReason::kForeignSender);
        continue;
      }
      if (to_pose) intake.pose_packet(u.data, u.size, rx_ns, t);
      else intake.wheel_packet(u.data, u.size, rx_ns, t);
    } else if (u.dst_port == d.command_port) {
      protocol::WheelCommandMessage m;
      const protocol::RejectReason r = protocol::decode(u.data, u.size, &m, d.limits, intake.auth_key());
      res.recorded_commands.add(r);
      if (r == protocol::RejectReason::kNone) {
        if (m.mode == protocol::CommandMode::kRun) ++res.recorded_run;
        else if (m.mode == protocol::CommandMode::kStop) ++res.recorded_stop;
        else ++res.recorded_hold;
        // The daemon sends a command every cycle: a longer silence is a stall of its loop.
        if (have_recorded && t - last_recorded_s > opt.stall_gap_s)
          res.stalls.push_back({last_recorded_s, t});
        have_recorded = true;
        last_recorded_s = t;
        Recorded& rec = recorded[pair_key(m.pose_sequence, m.wheel_sequence)];
        if (rec.count++ == 0) {
          rec.first = Cmd{m.mode, m.right_rad_s, m.left_rad_s};
          rec.t = t;
          recorded_order.push_back(pair_key(m.pose_sequence, m.wheel_sequence));
        }
      }
    } else {
      ++res.other_ports;
    }
  }
  // A read error ends the capture where it is (libpcap: "truncated dump file; tried to read ...
  // captured bytes, only got ..."): what was read is kept and reported.
  if (rc == -1) {
    res.truncated = true;
    res.truncation = printable_text(pcap_geterr(pc));
  }
  res.duration_s = t;

  CommandComparison& c = res.command_match;
  // In a stall or its settling time: the newest stall that began at or before t covers it.
  const auto after_stall = [&](double t_s) {
    const auto it = std::upper_bound(res.stalls.begin(), res.stalls.end(), t_s,
                                     [](double v, const RecordedStall& st) { return v < st.start_s; });
    return it != res.stalls.begin() && t_s <= std::prev(it)->end_s + opt.stall_settle_s;
  };
  double sq_right = 0.0, sq_left = 0.0;
  for (uint64_t key : recorded_order) {
    const Recorded& rec = recorded[key];
    const auto it = replayed_first.find(key);
    if (it == replayed_first.end()) {
      c.unmatched += rec.count;
      continue;
    }
    c.matched += rec.count;
    const Cmd& a = it->second;
    const Cmd& b = rec.first;
    const bool run = a.mode == protocol::CommandMode::kRun;  // speeds are 0 on the wire otherwise
    const double dr = std::fabs(a.right_rad_s - b.right_rad_s), dl = std::fabs(a.left_rad_s - b.left_rad_s);
    if (after_stall(rec.t)) {
      ++c.stall_pairs;
      if (a.mode != b.mode) {
        ++c.stall_mode_mismatches;
      } else if (run) {
        ++c.stall_run_pairs;
        c.stall_max_rad_s = std::max({c.stall_max_rad_s, dr, dl});
      }
      continue;
    }
    ++c.pairs;
    if (a.mode != b.mode) {
      ++c.mode_mismatches;
      continue;
    }
    if (!run) continue;
    ++c.run_pairs;
    c.max_right_rad_s = std::max(c.max_right_rad_s, dr);
    c.max_left_rad_s = std::max(c.max_left_rad_s, dl);
    sq_right += dr * dr;
    sq_left += dl * dl;
  }
  if (c.run_pairs > 0) {
    c.rms_right_rad_s = std::sqrt(sq_right / static_cast<double>(c.run_pairs));
    c.rms_left_rad_s = std::sqrt(sq_left / static_cast<double>(c.run_pairs));
  }
  res.pose = intake.pose_counts();
  res.wheel = intake.wheel_counts();
  res.mode_changes = core.mode_changes();
  res.counters = core.counters();
  res.final_state = core.state();
  return res;
}

Json to_json(const ReplayResult& r) {
  const CommandComparison& c = r.command_match;
  Json j;
  j["frames"] = r.frames;
  j["udp_packets"] = r.udp_packets;
  j["not_udp"] = r.not_udp;
  j["other_ports"] = r.other_ports;
  j["link_type"] = r.link_type;
  j["link_type_supported"] = r.link_type_supported;
  j["truncated"] = r.truncated;
  j["truncation"] = r.truncation;
  j["snaplen_truncated"] = r.snaplen_truncated;
  j["backwards_timestamps"] = r.backwards_timestamps;
  j["max_backwards_s"] = r.max_backwards_s;
  j["reanchored_gaps"] = r.reanchored_gaps;
  j["skipped_gap_s"] = r.skipped_gap_s;
  j["data_error"] = replay_data_error(r);
  j["duration_s"] = r.duration_s;
  j["packets"] = Json{{"pose", json_counts(r.pose)}, {"wheel_speeds", json_counts(r.wheel)},
                      {"recorded_commands", json_counts(r.recorded_commands)}};
  j["cycles"] = r.cycles;
  j["run_cycles"] = r.run_cycles;
  j["fallbacks"] = r.fallbacks;
  j["final_state"] = to_string(r.final_state);
  j["command_match"] = Json{{"matched", c.matched}, {"unmatched", c.unmatched}, {"pairs", c.pairs},
                            {"mode_mismatches", c.mode_mismatches}, {"run_pairs", c.run_pairs},
                            {"right_diff_rad_s", {{"max", c.max_right_rad_s}, {"rms", c.rms_right_rad_s}}},
                            {"left_diff_rad_s", {{"max", c.max_left_rad_s}, {"rms", c.rms_left_rad_s}}},
                            {"stall_pairs", c.stall_pairs},
                            {"stall_mode_mismatches", c.stall_mode_mismatches},
                            {"stall_run_pairs", c.stall_run_pairs},
                            {"stall_max_diff_rad_s", c.stall_max_rad_s}};
  Json stalls = Json::array();
  for (const RecordedStall& st : r.stalls)
    stalls.push_back(Json{{"start_s", st.start_s}, {"end_s", st.end_s}, {"gap_s", st.gap_s()}});
  j["recorded_stalls"] = stalls;
  return j;
}

bool replay_data_error(const ReplayResult& r) {
  return r.truncated || !r.link_type_supported || r.pose.received() + r.wheel.received() == 0;
}

std::vector<std::string> replay_warnings(const ReplayResult& r, const AppConfig& config,
                                         const ReplayOptions& options) {
  std::vector<std::string> w;
  const auto n = [](double v) { return number_text(v); };
  if (r.truncated) {
    w.push_back("capture cut short (" + r.truncation + "): results cover the " +
                std::to_string(r.frames) + " frames before, " + n(r.duration_s) + " s");
  }
  if (!r.link_type_supported) {
    const char* name = pcap_datalink_val_to_name(r.link_type);
    w.push_back("link type " + std::to_string(r.link_type) + " (" + (name ? name : "unknown") +
                ") is not read (Ethernet, BSD loopback, raw IPv4, Linux cooked v1 and v2 are): " +
                std::to_string(r.frames) + " frames skipped");
  } else if (r.udp_packets == 0) {
    w.push_back("no UDP/IPv4 datagram in " + std::to_string(r.frames) + " frames");
  } else if (r.pose.received() + r.wheel.received() == 0) {
    w.push_back("no datagram to daemon.pose_port " + std::to_string(config.daemon.pose_port) +
                " or daemon.wheel_port " + std::to_string(config.daemon.wheel_port) + " in " +
                std::to_string(r.udp_packets) + " UDP datagrams (a capture of another configuration?)");
  }
  if (r.snaplen_truncated > 0) {
    w.push_back(std::to_string(r.snaplen_truncated) +
                " frames cut by the capture's snaplen before the datagram's end: not replayed "
                "(capture with tcpdump -s 0)");
  }
  if (r.backwards_timestamps > 0) {
    w.push_back(std::to_string(r.backwards_timestamps) + " frames stamped before the previous one "
                "(largest step back " + n(r.max_backwards_s) + " s): replayed at the previous time");
  }
  if (r.reanchored_gaps > 0) {
    w.push_back(std::to_string(r.reanchored_gaps) + " gaps in capture time longer than " +
                n(options.max_gap_s) + " s re-anchored (" + n(r.skipped_gap_s) +
                " s not stepped through): replayed as clock steps, one control period long");
  }
  if (!r.stalls.empty()) {
    double longest_s = 0.0;
    for (const RecordedStall& st : r.stalls) longest_s = std::max(longest_s, st.gap_s());
    const CommandComparison& c = r.command_match;
    w.push_back(std::to_string(r.stalls.size()) + " stalls of the recorded loop (gaps in its command "
                "stream longer than " + n(options.stall_gap_s) + " s, the longest " + n(longest_s) +
                " s): " + std::to_string(c.stall_pairs) + " input pairs within " +
                n(options.stall_settle_s) + " s after them compared apart (" +
                std::to_string(c.stall_mode_mismatches) + " mode mismatches, max difference " +
                n(c.stall_max_rad_s) + " rad/s), not in the check");
  }
  return w;
}

}  // namespace skid
