// Offline replay of a packet capture (libpcap / tcpdump -w): UDP over IPv4 on loopback, Ethernet,
// raw IP or Linux cooked captures. The daemon's intake, estimator and controller run in packet
// time at the control rate, exactly as in skid-nmpcd, so a field recording can be re-run
// deterministically. Commands recorded in the capture are compared with the replayed ones of the
// same inputs (CommandComparison).
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "daemon_core/core.hpp"
#include "app_config/app_config.hpp"
#include "skid/protocol.hpp"
#include "runtime/summary_json.hpp"

namespace skid {

struct ReplayOptions {
  double print_every_s = 0.0;  // > 0: print a command line to `out` every this many seconds
  std::FILE* out = nullptr;
  std::FILE* commands_csv = nullptr;  // every replayed command
  double max_duration_s = 0.0;        // 0: the whole capture
  // A forward jump of the capture clock longer than this (an NTP step on the capturing host, a
  // capture paused and resumed) is re-anchored: the next frame is taken one control period after
  // the previous one instead of stepping every cycle through the gap. The daemon's clock is
  // monotonic, so a step of the capture clock is no time it lived through; a real silence that
  // long is reported (ReplayResult::reanchored_gaps) rather than re-run.
  double max_gap_s = 5.0;
  // Stalls of the recorded loop (the recording machine did not run the daemon: a VM pause, a
  // hog): a gap longer than stall_gap_s between two recorded commands (the daemon sends one every
  // cycle). The recorded commands of the stall and of stall_settle_s after it differ from the
  // replay's, which never stalled (the first cycle after a stall has a long time step, a
  // backlog of inputs, the rate limit's catch-up), so they are compared apart
  // (CommandComparison::stall_*) and never fail the check.
  double stall_gap_s = 0.03;     // 30 periods at 1 kHz: far above loopback capture jitter
  double stall_settle_s = 0.5;   // the controller's recovery from a 100 ms stall
  // Every replayed command as skid-nmpcd would send it (sequence: cycle index, sender_time_ns:
  // packet time), exact; for tests that write them into a capture.
  std::vector<protocol::WheelCommandMessage>* commands = nullptr;
};

// Recorded WHEEL_COMMANDs against the replayed ones, matched by their input pair (pose_sequence,
// wheel_sequence). Per pair the first recorded and the first replayed command are compared: both
// were computed in the first cycle that saw the newer of the two inputs. Later commands of a pair
// reuse those inputs at a later cycle (the estimate extrapolated further, the reference moved on),
// and the daemon and the replay repeat a pair a different number of times, so they are not
// compared. A pair that occurs twice (sender restart) is matched at its first occurrence.
struct CommandComparison {
  long matched = 0;    // recorded commands whose input pair the replay also produced
  long unmatched = 0;  // recorded commands whose input pair the replay never produced
  long pairs = 0;      // distinct matched pairs: compared once each
  long mode_mismatches = 0;  // pairs with different modes (RUN / HOLD / STOP)
  long run_pairs = 0;        // pairs RUN on both sides: the speeds below are over these
  double max_right_rad_s = 0.0, max_left_rad_s = 0.0;  // max |replayed - recorded|
  double rms_right_rad_s = 0.0, rms_left_rad_s = 0.0;
  double max_abs_rad_s() const { return max_right_rad_s > max_left_rad_s ? max_right_rad_s : max_left_rad_s; }
  // The pairs whose first recorded command falls in a stall of the recorded loop or within
  // ReplayOptions::stall_settle_s after it: compared apart, in none of the numbers above.
  long stall_pairs = 0, stall_mode_mismatches = 0, stall_run_pairs = 0;
  double stall_max_rad_s = 0.0;  // max |replayed - recorded| over both sides
};

// A gap in the recorded command stream (ReplayOptions::stall_gap_s), in packet time: the last
// recorded command before it and the first after it.
struct RecordedStall {
  double start_s = 0.0, end_s = 0.0;
  double gap_s() const { return end_s - start_s; }
};

struct ReplayResult {
  // Non-empty: nothing was replayed; exit_code says why: kExitNoInput (missing, a directory,
  // unreadable), kExitDataErr (not a capture libpcap reads) or kExitConfig (trajectory,
  // controller).
  std::string error;
  int exit_code = 0;
  int link_type = -1;                // the capture's DLT_* value
  bool link_type_supported = true;   // false: no frame was decoded (warnings())
  // The file ends inside a record (a capture cut short): the results cover the records before.
  bool truncated = false;
  std::string truncation;            // libpcap's message
  long frames = 0;            // pcap records
  long udp_packets = 0;       // UDP/IPv4 datagrams decoded from them
  long not_udp = 0;           // other frames (ARP, TCP, IPv6, fragments)
  long snaplen_truncated = 0; // frames cut by the capture's snaplen before the end of the datagram
  long backwards_timestamps = 0;  // frames stamped before the previous one: held at its time
  double max_backwards_s = 0.0;   // the largest such step back
  long reanchored_gaps = 0;       // forward gaps longer than ReplayOptions::max_gap_s
  double skipped_gap_s = 0.0;     // capture time they covered beyond one control period each
  long other_ports = 0;       // UDP to ports that are none of the three streams
  long foreign = 0;           // from senders not in daemon.allowed_senders (input streams)
  protocol::RejectCounters pose, wheel, recorded_commands;
  long recorded_run = 0, recorded_stop = 0, recorded_hold = 0;
  CommandComparison command_match;
  std::vector<RecordedStall> stalls;  // of the recorded loop, in order
  long cycles = 0, run_cycles = 0;
  long fallbacks = 0;
  double duration_s = 0.0;  // packet time covered
  std::vector<ModeChange> mode_changes;
  CoreCounters counters;
  WheelSpeeds last_command = WheelSpeeds::Zero();
  State final_state = State::kWaitData;
};

ReplayResult replay_pcap(const std::string& path, const AppConfig& config,
                         const ReplayOptions& options);
// What a reader of the results must know, one line each: a capture cut short, an unsupported link
// type, no UDP or no input-stream datagram, snaplen-cut frames, backwards timestamps,
// re-anchored gaps, stalls of the recorded loop. Empty for a clean capture.
std::vector<std::string> replay_warnings(const ReplayResult& r, const AppConfig& config,
                                         const ReplayOptions& options);
// True when the results cannot stand for the capture (skid-replay exits 65): cut short, link type
// unsupported, or no datagram of the pose and wheel-speed streams.
bool replay_data_error(const ReplayResult& r);
// skid-replay's --summary-json.
Json to_json(const ReplayResult& r);

}  // namespace skid
