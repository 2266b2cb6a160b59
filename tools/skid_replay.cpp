// skid-replay: re-run a packet capture (tcpdump -w, UDP/IPv4) through the daemon's intake,
// estimator and controller offline, in packet time. Prints packet counts per stream and reason,
// the commands it computes, how they compare with those recorded in the capture (matched by their
// input sequence numbers) and the mode changes.
//
//   tcpdump -i lo -w run.pcap udp and port '(47601 or 47602 or 47603)'
//   skid-replay run.pcap [--config FILE]... [--print-every-s 0.5] [--commands-csv out.csv]
//               [--max-command-diff-rad-s 0.05]   (exit 70 beyond it, or when nothing matched)
//               [--max-gap-s 5]   (longer jumps of the capture clock are re-anchored)
//               [--stall-gap-s 0.03 --stall-settle-s 0.5]   (stalls of the recorded loop)
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "cli.hpp"
#include "daemon_io.hpp"
#include "log.hpp"
#include "replay.hpp"
#include "skid_version.hpp"

int main(int argc, char** argv) {
  using namespace skid;
  CLI::App app{"skid-replay: replay a pcap of the daemon's UDP streams offline"};
  skid::add_version_flag(app, "skid-replay");
  std::string pcap_path, csv_path, summary_path;
  std::vector<std::string> config_files;
  ReplayOptions opt;
  opt.print_every_s = 1.0;
  app.add_option("pcap", pcap_path, "capture file (tcpdump -w)")->required();
  app.add_option("--config", config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--print-every-s", opt.print_every_s, "print a command every this many seconds (0: none)")
      ->check(bounded(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--commands-csv", csv_path, "write every replayed command");
  app.add_option("--max-duration-s", opt.max_duration_s, "stop after this much packet time (0: all)")
      ->check(bounded(0.0, 1e9))
      ->capture_default_str();
  app.add_option("--max-gap-s", opt.max_gap_s,
                 "a jump of the capture clock longer than this is re-anchored (taken as a clock "
                 "step, counted and reported) instead of stepped through")
      ->check(bounded(0.001, 86400.0))
      ->capture_default_str();
  app.add_option("--stall-gap-s", opt.stall_gap_s,
                 "a gap longer than this between two recorded commands is a stall of the recorded "
                 "loop: the commands from it to --stall-settle-s after it are compared apart and "
                 "never fail the check")
      ->check(bounded(1e-6, 86400.0))
      ->capture_default_str();
  app.add_option("--stall-settle-s", opt.stall_settle_s,
                 "how long after a stall of the recorded loop its commands are compared apart")
      ->check(bounded(0.0, 86400.0))
      ->capture_default_str();
  app.add_option("--summary-json", summary_path, "counts as JSON");
  double max_diff_rad_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no check
  app.add_option("--max-command-diff-rad-s", max_diff_rad_s,
                 "fail (exit 70) when a replayed RUN command differs from the recorded one of the same "
                 "inputs by more than this, or when no recorded command matched (default: no check)")
      ->check(bounded(0.0, 1e3));
  app.footer(help_footer(
      {{0, "replayed (and within --max-command-diff-rad-s when given)"},
       {kExitUsage, "usage: unknown flag, missing value, number not finite or out of range"},
       {kExitDataErr, "the capture is no pcap, is cut short (results printed up to the cut), has an "
                      "unsupported link type or no datagram of the pose and wheel-speed streams"},
       {kExitNoInput, "the capture or a --config file is missing, a directory or unreadable"},
       {kExitSoftware, "regression check failed: a command difference beyond "
                       "--max-command-diff-rad-s outside the stalls of the recorded loop, or no "
                       "recorded command matched"},
       {kExitCantCreate, "--commands-csv or --summary-json cannot be written"},
       {kExitConfig, "invalid configuration (the message names the key)"}},
      "without --config: " + std::string(kSystemConfigDir) +
          "/skid-nmpcd.yaml (run from the build tree: <source>/config/skid-nmpcd.yaml), the "
          "daemon's own; each --config is applied in order over the built-in defaults"));
  if (const int rc = parse_flags(app, "skid-replay", argc, argv); rc >= 0) return rc;
  AppConfig config;
  std::string error;
  if (const int rc = load_config_or_report("skid-replay", config_files,
                                           default_config_path("skid-nmpcd.yaml"), &config))
    return rc;
  if (const int rc = check_outputs("skid-replay", {{"--commands-csv", csv_path},
                                                   {"--summary-json", summary_path}}))
    return rc;
  UniqueFile csv;
  if (!csv_path.empty()) {
    csv.reset(std::fopen(csv_path.c_str(), "w"));
    if (!csv) {
      report("skid-replay", "--commands-csv %s: cannot write: %s", csv_path.c_str(), std::strerror(errno));
      return kExitCantCreate;
    }
    std::fprintf(csv.get(), "time_s,trajectory_time_s,state,right_rad_s,left_rad_s,pose_seq,wheel_seq,fallback\n");
  }
  opt.out = stdout;
  opt.commands_csv = csv.get();
  const ReplayResult r = replay_pcap(pcap_path, config, opt);
  csv.reset();
  if (!r.error.empty()) {
    report("skid-replay", "%s", r.error.c_str());
    return r.exit_code;
  }
  std::printf("frames %ld, UDP/IPv4 %ld, other frames %ld, snaplen-cut %ld, other ports %ld, packet time %.3f s\n",
              r.frames, r.udp_packets, r.not_udp, r.snaplen_truncated, r.other_ports, r.duration_s);
  std::printf("capture clock: %ld backwards timestamps (largest %.6g s), %ld gaps re-anchored (%.6g s skipped)%s\n",
              r.backwards_timestamps, r.max_backwards_s, r.reanchored_gaps, r.skipped_gap_s,
              r.truncated ? ", cut short" : "");
  std::printf("pose:          %s\n", r.pose.to_string().c_str());
  std::printf("wheel speeds:  %s\n", r.wheel.to_string().c_str());
  std::printf("recorded commands: %s (run %ld, hold %ld, stop %ld)\n", r.recorded_commands.to_string().c_str(),
              r.recorded_run, r.recorded_hold, r.recorded_stop);
  std::printf("replayed: %ld cycles, %ld in RUN, %ld fallbacks, backlog dropped pose %ld wheel %ld, final %s\n",
              r.cycles, r.run_cycles, r.fallbacks, r.counters.pose_backlog_dropped,
              r.counters.wheel_backlog_dropped, to_string(r.final_state));
  const CommandComparison& c = r.command_match;
  std::printf("recorded vs replayed: %ld matched (%ld input pairs), %ld unmatched, %ld mode mismatches; "
              "%ld RUN pairs: |right diff| max %.3g rms %.3g, |left diff| max %.3g rms %.3g rad/s\n",
              c.matched, c.pairs, c.unmatched, c.mode_mismatches, c.run_pairs, c.max_right_rad_s,
              c.rms_right_rad_s, c.max_left_rad_s, c.rms_left_rad_s);
  double longest_stall_s = 0.0;
  for (const RecordedStall& st : r.stalls) longest_stall_s = std::max(longest_stall_s, st.gap_s());
  std::printf("stalls of the recorded loop: %zu (gaps > %g s in its command stream, longest %.3g s); "
              "compared apart, %g s after each: %ld input pairs, %ld mode mismatches, %ld RUN pairs, "
              "|diff| max %.3g rad/s\n",
              r.stalls.size(), opt.stall_gap_s, longest_stall_s, opt.stall_settle_s, c.stall_pairs,
              c.stall_mode_mismatches, c.stall_run_pairs, c.stall_max_rad_s);
  for (const ModeChange& m : r.mode_changes)
    std::printf("mode %s -> %s at %.3f s (%s)\n", to_string(m.from), to_string(m.to), m.time_s, m.reason);
  std::fflush(stdout);
  for (const std::string& w : replay_warnings(r, config, opt)) report("skid-replay", "warning: %s", w.c_str());
  if (!summary_path.empty() && !write_json_file(summary_path, to_json(r), &error)) {
    report("skid-replay", "--summary-json %s", error.c_str());
    return kExitCantCreate;
  }
  if (replay_data_error(r)) return kExitDataErr;
  if (!std::isnan(max_diff_rad_s)) {
    if (c.matched == 0) {
      report("skid-replay", "no recorded command matched a replayed one");
      return kExitSoftware;
    }
    if (c.max_abs_rad_s() > max_diff_rad_s) {
      report("skid-replay", "command difference %.6g rad/s exceeds --max-command-diff-rad-s %g",
             c.max_abs_rad_s(), max_diff_rad_s);
      return kExitSoftware;
    }
  }
  return 0;
}
