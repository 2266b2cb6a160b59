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
#include <string>
#include <vector>

#include "runtime/cli.hpp"
#include "runtime/daemon_io.hpp"
#include "runtime/log.hpp"
#include "skid-replay/replay.hpp"
#include "skid_version.hpp"

namespace {
using namespace skid;

// A step's "the process goes on", as parse_flags() has it; any other value is the exit code.
constexpr int kGoOn = -1;

struct ReplayFlags {
  std::string pcap_path, csv_path, summary_path;
  std::vector<std::string> config_files;
  ReplayOptions opt;
  double max_diff_rad_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no check
};

int parse_command_line(int argc, char** argv, ReplayFlags* f) {
  CLI::App app{"skid-replay: replay a pcap of the daemon's UDP streams offline"};
  skid::add_version_flag(app, "skid-replay");
  ReplayOptions& opt = f->opt;
  opt.print_every_s = 1.0;
  app.add_option("pcap", f->pcap_path, "capture file (tcpdump -w)")->required();
  app.add_option("--config", f->config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--print-every-s", opt.print_every_s, "print a command every this many seconds (0: none)")
      ->check(bounded(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--commands-csv", f->csv_path, "write every replayed command");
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
  app.add_option("--summary-json", f->summary_path, "counts as JSON");
  app.add_option("--max-command-diff-rad-s", f->max_diff_rad_s,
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
  return parse_flags(app, "skid-replay", argc, argv);
}

// The daemon's configuration (its default file) and the outputs checked writable.
int load_and_check(const ReplayFlags& f, AppConfig* config) {
  if (const int rc = load_config_or_report("skid-replay", f.config_files,
                                           default_config_path("skid-nmpcd.yaml"), config))
    return rc;
  if (const int rc = check_outputs("skid-replay", {{"--commands-csv", f.csv_path},
                                                   {"--summary-json", f.summary_path}}))
    return rc;
  return kGoOn;
}

// --commands-csv with its header, when given; false (reported) when it cannot be written.
bool open_commands_csv(const std::string& path, UniqueFile* csv) {
  if (path.empty()) return true;
  csv->reset(std::fopen(path.c_str(), "w"));
  if (!*csv) {
    report("skid-replay", "--commands-csv %s: cannot write: %s", path.c_str(), std::strerror(errno));
    return false;
  }
  std::fprintf(csv->get(), "time_s,trajectory_time_s,state,right_rad_s,left_rad_s,pose_seq,wheel_seq,fallback\n");
  return true;
}

// What the capture held and what the replay did with it.
void print_counts(const ReplayResult& r) {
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
}

// The recorded commands against the replayed ones (the stalls of the recorded loop apart) and the
// mode changes.
void print_comparison(const ReplayResult& r, const ReplayOptions& opt) {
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
}

// The results on stdout, flushed before the warnings on stderr so that a terminal shows them in
// this order.
void report_results(const ReplayResult& r, const AppConfig& config, const ReplayOptions& opt) {
  print_counts(r);
  print_comparison(r, opt);
  std::fflush(stdout);
  for (const std::string& w : replay_warnings(r, config, opt)) report("skid-replay", "warning: %s", w.c_str());
}

// --summary-json, when given; false (reported) when it cannot be written.
bool write_summary(const std::string& path, const ReplayResult& r) {
  std::string error;
  if (!path.empty() && !write_json_file(path, to_json(r), &error)) {
    report("skid-replay", "--summary-json %s", error.c_str());
    return false;
  }
  return true;
}

// kExitDataErr for a capture whose data is bad, kExitSoftware when --max-command-diff-rad-s
// fails (reported), 0 otherwise.
int exit_code(const ReplayResult& r, double max_diff_rad_s) {
  if (replay_data_error(r)) return kExitDataErr;
  if (std::isnan(max_diff_rad_s)) return 0;
  const CommandComparison& c = r.command_match;
  if (c.matched == 0) {
    report("skid-replay", "no recorded command matched a replayed one");
    return kExitSoftware;
  }
  if (c.max_abs_rad_s() > max_diff_rad_s) {
    report("skid-replay", "command difference %.6g rad/s exceeds --max-command-diff-rad-s %g",
           c.max_abs_rad_s(), max_diff_rad_s);
    return kExitSoftware;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  ReplayFlags flags;
  if (const int rc = parse_command_line(argc, argv, &flags); rc != kGoOn) return rc;
  AppConfig config;
  if (const int rc = load_and_check(flags, &config); rc != kGoOn) return rc;
  UniqueFile csv;
  if (!open_commands_csv(flags.csv_path, &csv)) return kExitCantCreate;
  flags.opt.out = stdout;
  flags.opt.commands_csv = csv.get();
  const ReplayResult r = replay_pcap(flags.pcap_path, config, flags.opt);
  csv.reset();
  if (!r.error.empty()) {
    report("skid-replay", "%s", r.error.c_str());
    return r.exit_code;
  }
  report_results(r, config, flags.opt);
  if (!write_summary(flags.summary_path, r)) return kExitCantCreate;
  return exit_code(r, flags.max_diff_rad_s);
}
