// skid-replay: a capture written with libpcap's pcap_dump (Ethernet/IPv4/UDP frames, as
// `tcpdump -i lo -w` writes them) from synthetic packets is replayed through the daemon's code.
#include <gtest/gtest.h>
#include <unistd.h>
#include <pcap/pcap.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <sys/stat.h>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <vector>

#include "runtime/daemon_io.hpp"
#include "support/pcap_writer.hpp"
#include "skid-replay/replay.hpp"
#include "skid/protocol.hpp"

namespace skid {
namespace {

// Unique per process: two builds may run their tests at the same time.
std::string tmp_path(const std::string& name) {
  return ::testing::TempDir() + "skid" + std::to_string(::getpid()) + "_" + name;
}

constexpr int kPosePort = 47601, kWheelPort = 47602, kCmdPort = 47603;

// Ethernet + IPv4 + UDP frames and the capture file: tests/support/pcap_writer.hpp.
using Capture = testing::PcapWriter;
std::vector<uint8_t> frame(uint32_t src_ip, uint16_t dst_port, const uint8_t* data, std::size_t n) {
  return testing::udp_frame(src_ip, dst_port, data, n);
}

struct Written {
  long poses = 0, wheels = 0, bad_crc = 0, foreign = 0, commands = 0;
};

// 2 s of a platform standing at the reference start: wheels at 1 kHz, VSLAM at 20 Hz with 60 ms
// latency, some corrupted and foreign packets, the daemon's commands, and a non-IP frame.
// With `commands`: those instead of the HOLD commands, command i sent 0.4 ms after its cycle at
// sequence * period_s (where the daemon would send it; the input packets are the same, so the
// replay's cycles see the same inputs).
// The capture clock: nominal time -> ns after the capture's base time (a step or a gap in it).
using ClockMap = std::function<int64_t(double t_s)>;

Written write_capture(const std::string& path, double duration_s,
                      const std::vector<protocol::WheelCommandMessage>* commands = nullptr,
                      double period_s = 0.005, const ClockMap& clock = nullptr) {
  Capture cap(path);
  const auto add = [&](double t_s, uint32_t src, uint16_t port, const uint8_t* data, std::size_t n) {
    if (!clock) return cap.add(t_s, src, port, data, n);
    const std::vector<uint8_t> f = frame(src, port, data, n);
    cap.add_raw_ns(clock(t_s), f, f.size());
  };
  EXPECT_TRUE(cap.ok());
  Written w;
  uint8_t buf[protocol::kMaxMessageSize];
  const uint32_t local = 0x7F000001, other = 0x7F000002;
  const uint64_t clock0 = 5000000000ULL;  // the sender's clock, unrelated to the capture's
  std::size_t next_cmd = 0;
  for (int k = 0; k < static_cast<int>(duration_s * 1000); ++k) {
    const double t = 0.001 * k;
    const uint64_t now_ns = clock0 + static_cast<uint64_t>(k) * 1000000ULL;
    protocol::WheelSpeedsMessage wm;
    wm.sequence = static_cast<uint32_t>(k);
    wm.sender_time_ns = now_ns;
    wm.sample_time_ns = now_ns;
    wm.wheel_rad_s = {0.0, 0.0, 0.0, 0.0};
    std::size_t n = protocol::encode(wm, buf, sizeof buf);
    add(t, local, kWheelPort, buf, n);
    ++w.wheels;
    if (k % 50 == 0 && k >= 60) {
      protocol::PoseMessage pm;
      pm.sequence = static_cast<uint32_t>(k / 50);
      pm.sender_time_ns = now_ns;
      pm.capture_time_ns = now_ns - 60000000ULL;
      n = protocol::encode(pm, buf, sizeof buf);
      add(t + 0.0001, local, kPosePort, buf, n);
      ++w.poses;
      buf[30] ^= 0xFF;  // corrupted copy
      add(t + 0.0002, local, kPosePort, buf, n);
      ++w.bad_crc;
      buf[30] ^= 0xFF;
      add(t + 0.0003, other, kPosePort, buf, n);  // valid bytes, wrong sender
      ++w.foreign;
    }
    if (commands) {
      for (; next_cmd < commands->size(); ++next_cmd) {
        const double cycle_s = (*commands)[next_cmd].sequence * period_s;
        if (cycle_s >= t + 0.0005) break;  // a later millisecond's
        n = protocol::encode((*commands)[next_cmd], buf, sizeof buf);
        add(cycle_s + 0.0004, local, kCmdPort, buf, n);
        ++w.commands;
      }
    } else if (k % 100 == 0) {
      protocol::WheelCommandMessage cm;
      cm.sequence = static_cast<uint32_t>(k / 100);
      cm.mode = protocol::CommandMode::kHold;
      n = protocol::encode(cm, buf, sizeof buf);
      add(t + 0.0004, local, kCmdPort, buf, n);
      ++w.commands;
    }
  }
  // An ARP frame: not IPv4, skipped.
  std::vector<uint8_t> arp(42, 0);
  arp[12] = 0x08;
  arp[13] = 0x06;
  if (clock) cap.add_raw_ns(clock(duration_s - 0.0005), arp, arp.size());
  else cap.add_raw(duration_s - 0.0005, arp);
  return w;
}

AppConfig replay_config() {
  AppConfig c;
  c.daemon.control_rate_hz = 200.0;  // fewer solver calls: the test stays fast
  c.daemon.pose_port = kPosePort;
  c.daemon.wheel_port = kWheelPort;
  c.daemon.command_port = kCmdPort;
  // The captured platform stands at the origin heading 0; the default trajectory starts there
  // with another heading: the start gate (tested in daemon_core_test) is opened for the replay.
  c.daemon.start.max_heading_error_rad = 3.14159;
  c.daemon.max_path_heading_error_rad = 3.14159;  // the off-path guard's heading limit with it
  return c;
}

TEST(Replay, CountsEveryStreamAndRunsTheController) {
  const std::string path = tmp_path("replay_test.pcap");
  const Written w = write_capture(path, 2.0);
  const ReplayResult r = replay_pcap(path, replay_config(), ReplayOptions());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.frames, r.udp_packets + 1);
  EXPECT_EQ(r.udp_packets, w.wheels + w.poses + w.bad_crc + w.foreign + w.commands);
  EXPECT_EQ(r.not_udp, 1);  // the ARP frame
  EXPECT_EQ(static_cast<long>(r.wheel.accepted()), w.wheels);
  EXPECT_EQ(static_cast<long>(r.pose.accepted()), w.poses);
  EXPECT_EQ(static_cast<long>(r.pose[protocol::RejectReason::kBadCrc]), w.bad_crc);
  EXPECT_EQ(static_cast<long>(r.pose[protocol::RejectReason::kForeignSender]), w.foreign);
  EXPECT_EQ(r.foreign, w.foreign);
  EXPECT_EQ(static_cast<long>(r.recorded_commands.accepted()), w.commands);
  EXPECT_EQ(r.recorded_hold, w.commands);
  EXPECT_NEAR(r.duration_s, 2.0, 0.01);
  EXPECT_NEAR(static_cast<double>(r.cycles), 2.0 * 200.0, 2.0);
  // Pose and wheel speeds arrived: initialised and running in packet time.
  ASSERT_FALSE(r.mode_changes.empty());
  EXPECT_EQ(r.mode_changes[0].to, State::kRun);
  EXPECT_STREQ(r.mode_changes[0].reason, "started");
  // The first pose arrives at 100 ms; the next 200 Hz cycle (105 ms) starts.
  EXPECT_NEAR(r.mode_changes[0].time_s, 0.105, 1e-6);
  EXPECT_GT(r.run_cycles, 300);
  for (int i = 0; i < 2; ++i) EXPECT_TRUE(std::isfinite(r.last_command(i)));
}

TEST(Replay, IsDeterministic) {
  const std::string path = tmp_path("replay_det.pcap");
  write_capture(path, 1.0);
  const std::string a = tmp_path("replay_a.csv"), b = tmp_path("replay_b.csv");
  for (const auto& out : {a, b}) {
    ReplayOptions o;
    o.commands_csv = std::fopen(out.c_str(), "w");
    ASSERT_NE(o.commands_csv, nullptr);
    const ReplayResult r = replay_pcap(path, replay_config(), o);
    std::fclose(o.commands_csv);
    ASSERT_TRUE(r.error.empty()) << r.error;
  }
  std::ifstream fa(a), fb(b);
  const std::string sa((std::istreambuf_iterator<char>(fa)), {}), sb((std::istreambuf_iterator<char>(fb)), {});
  EXPECT_GT(sa.size(), 1000u);
  EXPECT_EQ(sa, sb);
}

TEST(Replay, MissingOrBrokenFilesAreErrors) {
  const ReplayResult missing = replay_pcap("/nonexistent.pcap", replay_config(), ReplayOptions());
  EXPECT_FALSE(missing.error.empty());
  EXPECT_EQ(missing.exit_code, kExitNoInput);
  const ReplayResult dir = replay_pcap(::testing::TempDir(), replay_config(), ReplayOptions());
  EXPECT_NE(dir.error.find("directory"), std::string::npos) << dir.error;
  EXPECT_EQ(dir.exit_code, kExitNoInput);
  const std::string junk = tmp_path("junk.pcap");
  std::ofstream(junk) << "this is not a capture";
  const ReplayResult bad = replay_pcap(junk, replay_config(), ReplayOptions());
  EXPECT_FALSE(bad.error.empty());
  EXPECT_EQ(bad.exit_code, kExitDataErr);  // readable, but no capture
}

TEST(Replay, TheToolPrintsCountsAndExitsZero) {
  const std::string path = tmp_path("replay_tool.pcap");
  const Written w = write_capture(path, 1.0);
  const std::string cfg = tmp_path("replay_tool.yaml");
  std::ofstream(cfg) << "daemon: {control_rate_hz: 200, pose_port: 47601, wheel_port: 47602, command_port: 47603, max_path_heading_error_rad: 3.14159, start: {max_heading_error_rad: 3.14159}}\n";
  const std::string cmd = std::string(SKID_BINARY_DIR) + "/bin/skid-replay " + path + " --config " + cfg +
                          " --print-every-s 0.5 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char line[512];
  while (std::fgets(line, sizeof line, p)) out += line;
  const int rc = pclose(p);
  EXPECT_EQ(WEXITSTATUS(rc), 0) << out;
  EXPECT_NE(out.find("accepted " + std::to_string(w.wheels)), std::string::npos) << out;
  EXPECT_NE(out.find("bad_crc " + std::to_string(w.bad_crc)), std::string::npos) << out;
  EXPECT_NE(out.find("mode WAIT_DATA -> RUN"), std::string::npos) << out;
  const std::string bad = std::string(SKID_BINARY_DIR) + "/bin/skid-replay /nonexistent.pcap --config " + cfg + " >/dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), kExitNoInput);
}

// skid-replay as a process: exit code and stdout + stderr.
int run_replay_tool(const std::string& pcap, const std::string& flags, std::string* out) {
  const std::string cfg = tmp_path("replay_tool_cfg.yaml");
  std::ofstream(cfg) << "daemon: {control_rate_hz: 200, pose_port: 47601, wheel_port: 47602, command_port: 47603, max_path_heading_error_rad: 3.14159, start: {max_heading_error_rad: 3.14159}}\n";
  const std::string cmd = std::string(SKID_BINARY_DIR) + "/bin/skid-replay " + pcap + " --config " + cfg +
                          " --print-every-s 0 " + flags + " 2>&1";
  std::FILE* f = popen(cmd.c_str(), "r");
  if (!f) return -1;
  char line[1024];
  while (std::fgets(line, sizeof line, f)) *out += line;
  return WEXITSTATUS(pclose(f));
}

// The replayed commands of a capture written back into it as recorded commands: every one is
// matched by its input pair and agrees exactly (same code, same inputs); a perturbed one shows
// up as the max difference, a second command of a pair is not compared, an unknown pair is
// unmatched, and the tool's threshold check fails on the perturbation.
// The commands the replay computes for the 2 s capture without recorded ones (written to `plain`).
std::vector<protocol::WheelCommandMessage> replayed_commands(const std::string& plain, ReplayResult* r0) {
  const std::vector<protocol::WheelCommandMessage> none;
  write_capture(plain, 2.0, &none);
  std::vector<protocol::WheelCommandMessage> cmds;
  ReplayOptions o;
  o.commands = &cmds;
  *r0 = replay_pcap(plain, replay_config(), o);
  return cmds;
}

TEST(Replay, RecordedCommandsAreMatchedByTheirInputs) {
  const std::string plain = tmp_path("replay_plain.pcap");
  ReplayResult r0;
  const std::vector<protocol::WheelCommandMessage> cmds = replayed_commands(plain, &r0);
  ASSERT_TRUE(r0.error.empty()) << r0.error;
  ASSERT_EQ(static_cast<long>(cmds.size()), r0.cycles);
  EXPECT_EQ(r0.command_match.matched, 0);
  EXPECT_EQ(r0.command_match.unmatched, 0);

  const std::string same = tmp_path("replay_same.pcap");
  const Written w = write_capture(same, 2.0, &cmds);
  ASSERT_EQ(w.commands, static_cast<long>(cmds.size()));
  const ReplayResult r = replay_pcap(same, replay_config(), ReplayOptions());
  ASSERT_TRUE(r.error.empty()) << r.error;
  const CommandComparison& c = r.command_match;
  EXPECT_EQ(c.matched, w.commands);
  EXPECT_EQ(c.unmatched, 0);
  EXPECT_EQ(c.mode_mismatches, 0);
  EXPECT_GT(c.run_pairs, 300);
  EXPECT_LE(c.max_right_rad_s, 1e-12);
  EXPECT_LE(c.max_left_rad_s, 1e-12);
  EXPECT_LE(c.rms_right_rad_s, 1e-12);
  // The recorded commands do not change the replay.
  EXPECT_EQ(r.run_cycles, r0.run_cycles);
  EXPECT_TRUE(r.last_command == r0.last_command);

  // One RUN command off by 0.01 rad/s on the right; a second command of another pair (not
  // compared: only the first of a pair is); a command of inputs that never occurred.
  std::vector<protocol::WheelCommandMessage> rec = cmds;
  std::size_t i = rec.size() / 2;
  while (i < rec.size() && rec[i].mode != protocol::CommandMode::kRun) ++i;
  ASSERT_LT(i, rec.size() - 2);
  rec[i].right_rad_s += 0.01;
  protocol::WheelCommandMessage second = rec[i + 1];
  second.right_rad_s += 1.0;
  rec.insert(rec.begin() + static_cast<long>(i) + 2, second);
  protocol::WheelCommandMessage unknown = rec[i + 3];
  unknown.pose_sequence = 999999;
  rec.insert(rec.begin() + static_cast<long>(i) + 4, unknown);
  const std::string perturbed = tmp_path("replay_perturbed.pcap");
  const Written wp = write_capture(perturbed, 2.0, &rec);
  ASSERT_EQ(wp.commands, w.commands + 2);
  const ReplayResult rp = replay_pcap(perturbed, replay_config(), ReplayOptions());
  ASSERT_TRUE(rp.error.empty()) << rp.error;
  const CommandComparison& p = rp.command_match;
  EXPECT_EQ(p.matched, w.commands + 1);
  EXPECT_EQ(p.unmatched, 1);
  EXPECT_EQ(p.pairs, c.pairs);
  EXPECT_EQ(p.run_pairs, c.run_pairs);
  EXPECT_NEAR(p.max_right_rad_s, 0.01, 1e-9);
  EXPECT_LE(p.max_left_rad_s, 1e-12);
  EXPECT_NEAR(p.rms_right_rad_s, 0.01 / std::sqrt(static_cast<double>(p.run_pairs)), 1e-9);

  // A recorded HOLD where the replay ran: a mode mismatch, not a speed difference.
  std::vector<protocol::WheelCommandMessage> held = cmds;
  held[i].mode = protocol::CommandMode::kHold;
  held[i].right_rad_s = held[i].left_rad_s = 0.0;
  const std::string held_path = tmp_path("replay_held.pcap");
  write_capture(held_path, 2.0, &held);
  const ReplayResult rh = replay_pcap(held_path, replay_config(), ReplayOptions());
  EXPECT_EQ(rh.command_match.mode_mismatches, 1);
  EXPECT_EQ(rh.command_match.run_pairs, c.run_pairs - 1);
  EXPECT_LE(rh.command_match.max_abs_rad_s(), 1e-12);

  // The tool as a regression check.
  const std::string json = tmp_path("replay_match.json");
  const auto tool = run_replay_tool;
  std::string out;
  EXPECT_EQ(tool(same, "--max-command-diff-rad-s 1e-9 --summary-json " + json, &out), 0) << out;
  EXPECT_NE(out.find("recorded vs replayed: " + std::to_string(w.commands) + " matched"), std::string::npos) << out;
  std::ifstream fj(json);
  const std::string sj((std::istreambuf_iterator<char>(fj)), {});
  const Json cm = Json::parse(sj)["command_match"];
  EXPECT_EQ(cm["matched"], w.commands) << sj;
  EXPECT_EQ(cm["unmatched"], 0) << sj;
  out.clear();
  EXPECT_EQ(tool(perturbed, "--max-command-diff-rad-s 0.005", &out), kExitSoftware) << out;
  EXPECT_NE(out.find("exceeds --max-command-diff-rad-s"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(tool(perturbed, "--max-command-diff-rad-s 0.02", &out), 0) << out;
  out.clear();
  EXPECT_EQ(tool(perturbed, "", &out), 0) << out;  // no flag: no check
  out.clear();
  EXPECT_EQ(tool(plain, "--max-command-diff-rad-s 1", &out), kExitSoftware) << out;  // nothing to compare
  EXPECT_NE(out.find("no recorded command matched"), std::string::npos) << out;
}

// Every field the comparison reads (docs/daemon.md, "skid-replay"), perturbed in one RUN command
// in turn: each shows up in its own figure and in no other, so a comparison that reads one field
// twice or skips one fails here. The speeds are compared as |replayed - recorded| per side, the
// mode as a mismatch, the input pair (pose_sequence, wheel_sequence) is the key: a changed one is
// unmatched. The trajectory time is not compared (the same inputs at the same time give it).
TEST(Replay, EveryComparedFieldIsReportedWhenPerturbed) {
  const std::string plain = tmp_path("replay_fields_plain.pcap");
  ReplayResult r0;
  const std::vector<protocol::WheelCommandMessage> cmds = replayed_commands(plain, &r0);
  ASSERT_TRUE(r0.error.empty()) << r0.error;
  std::size_t i = cmds.size() / 2;
  while (i < cmds.size() && cmds[i].mode != protocol::CommandMode::kRun) ++i;
  ASSERT_LT(i, cmds.size());
  constexpr double kOff = 0.01;  // rad/s
  struct Field {
    const char* name;
    std::function<void(protocol::WheelCommandMessage*)> perturb;
    // What the comparison reports: speed differences per side, mode mismatches, unmatched.
    double right, left;
    long mode_mismatches, unmatched;
  };
  const std::vector<Field> fields = {
      {"right_rad_s", [](auto* m) { m->right_rad_s += kOff; }, kOff, 0.0, 0, 0},
      {"left_rad_s", [](auto* m) { m->left_rad_s -= kOff; }, 0.0, kOff, 0, 0},
      {"mode HOLD", [](auto* m) { m->mode = protocol::CommandMode::kHold; }, 0.0, 0.0, 1, 0},
      {"mode STOP", [](auto* m) { m->mode = protocol::CommandMode::kStop; }, 0.0, 0.0, 1, 0},
      {"pose_sequence", [](auto* m) { m->pose_sequence += 1000000; }, 0.0, 0.0, 0, 1},
      {"wheel_sequence", [](auto* m) { m->wheel_sequence += 1000000; }, 0.0, 0.0, 0, 1},
  };
  for (const Field& f : fields) {
    std::vector<protocol::WheelCommandMessage> rec = cmds;
    f.perturb(&rec[i]);
    const std::string path = tmp_path("replay_field.pcap");
    write_capture(path, 2.0, &rec);
    const ReplayResult r = replay_pcap(path, replay_config(), ReplayOptions());
    ASSERT_TRUE(r.error.empty()) << f.name << ": " << r.error;
    const CommandComparison& c = r.command_match;
    EXPECT_NEAR(c.max_right_rad_s, f.right, 1e-9) << f.name;
    EXPECT_NEAR(c.max_left_rad_s, f.left, 1e-9) << f.name;
    EXPECT_EQ(c.mode_mismatches, f.mode_mismatches) << f.name;
    EXPECT_EQ(c.unmatched, f.unmatched) << f.name;
    EXPECT_EQ(c.matched, static_cast<long>(cmds.size()) - f.unmatched) << f.name;
    std::remove(path.c_str());
  }
  std::remove(plain.c_str());
}

// A capture of a recording machine that stalled twice for 100 ms: no recorded command in the
// stalls, and the commands after each differ from the replay's (by 0.03 rad/s here, as the
// daemon's do after its long first cycle). The stalls are found, those commands are compared
// apart and the check passes; without stall detection the same capture fails, and a modified
// command away from the stalls still fails.
TEST(Replay, StallsOfTheRecordedLoopAreReportedApartFromDisagreements) {
  const std::string plain = tmp_path("replay_stall_plain.pcap");
  const std::vector<protocol::WheelCommandMessage> none;
  write_capture(plain, 2.0, &none);
  std::vector<protocol::WheelCommandMessage> cmds;
  ReplayOptions o;
  o.commands = &cmds;
  ASSERT_TRUE(replay_pcap(plain, replay_config(), o).error.empty());
  const double period_s = 0.005, stall_s = 0.1, settle_s = 0.2, off_rad_s = 0.03;
  const double stall_at_s[2] = {0.8, 1.4};
  std::vector<protocol::WheelCommandMessage> rec;
  long perturbed = 0;
  for (protocol::WheelCommandMessage m : cmds) {
    const double t = m.sequence * period_s;
    bool in_stall = false, after = false;
    for (double a : stall_at_s) {
      in_stall = in_stall || (t >= a && t < a + stall_s);
      after = after || (t >= a + stall_s && t < a + stall_s + 0.5 * settle_s);
    }
    if (in_stall) continue;
    if (after && m.mode == protocol::CommandMode::kRun) {
      m.right_rad_s += off_rad_s;
      ++perturbed;
    }
    rec.push_back(m);
  }
  ASSERT_GT(perturbed, 10) << "the commands after the stalls must be RUN";
  const std::string stalled = tmp_path("replay_stalled.pcap");
  write_capture(stalled, 2.0, &rec);
  ReplayOptions so;
  so.stall_settle_s = settle_s;
  const ReplayResult r = replay_pcap(stalled, replay_config(), so);
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_EQ(r.stalls.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(r.stalls[i].start_s, stall_at_s[i] - period_s, 0.001);
    EXPECT_NEAR(r.stalls[i].gap_s(), stall_s + period_s, 0.001);
  }
  const CommandComparison& c = r.command_match;
  EXPECT_EQ(c.unmatched, 0);
  EXPECT_GE(c.stall_run_pairs, perturbed);
  EXPECT_NEAR(c.stall_max_rad_s, off_rad_s, 1e-9);
  EXPECT_EQ(c.stall_mode_mismatches, 0);
  EXPECT_LE(c.max_abs_rad_s(), 1e-12) << "no disagreement outside the stalls";
  EXPECT_EQ(c.matched, static_cast<long>(rec.size()));
  // The unstalled capture of the same commands has no stall.
  const std::string same = tmp_path("replay_stall_same.pcap");
  write_capture(same, 2.0, &cmds);
  EXPECT_TRUE(replay_pcap(same, replay_config(), so).stalls.empty());

  std::string out;
  const std::string settle = " --stall-settle-s " + std::to_string(settle_s);
  EXPECT_EQ(run_replay_tool(stalled, "--max-command-diff-rad-s 0.005" + settle, &out), 0) << out;
  EXPECT_NE(out.find("stalls of the recorded loop: 2 "), std::string::npos) << out;
  EXPECT_NE(out.find("warning: 2 stalls of the recorded loop"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run_replay_tool(stalled, "--max-command-diff-rad-s 0.005 --stall-gap-s 1000" + settle, &out),
            kExitSoftware)
      << "without stall detection the stalls fail the check\n" << out;
  // A real disagreement between the two stalls' settling windows: still a failure.
  std::vector<protocol::WheelCommandMessage> bad = rec;
  std::size_t i = 0;
  while (i < bad.size() && !(bad[i].sequence * period_s >= 1.15 &&
                             bad[i].mode == protocol::CommandMode::kRun)) ++i;
  ASSERT_LT(i, bad.size());
  ASSERT_LT(bad[i].sequence * period_s, stall_at_s[1]);
  bad[i].left_rad_s -= 0.01;
  const std::string modified = tmp_path("replay_stalled_modified.pcap");
  write_capture(modified, 2.0, &bad);
  out.clear();
  EXPECT_EQ(run_replay_tool(modified, "--max-command-diff-rad-s 0.005" + settle, &out), kExitSoftware) << out;
  EXPECT_NE(out.find("exceeds --max-command-diff-rad-s"), std::string::npos) << out;
  const ReplayResult rb = replay_pcap(modified, replay_config(), so);
  EXPECT_NEAR(rb.command_match.max_left_rad_s, 0.01, 1e-9);
  EXPECT_NEAR(rb.command_match.stall_max_rad_s, off_rad_s, 1e-9);
}

// A capture clock that jumps a year forward after 1 s (an NTP step on the capturing host): the
// replay must not step 3e10 cycles through it (hours at 100 % CPU), and, the daemon's clock
// being monotonic, the streams continue as one run. A jump under the bound is stepped through.
TEST(Replay, GapsLongerThanTheBoundAreReanchoredNotSteppedThrough) {
  const double year_s = 365.0 * 86400.0;
  const std::string path = tmp_path("replay_gap.pcap");
  write_capture(path, 2.0, nullptr, 0.005, [&](double t) {
    return static_cast<int64_t>(std::llround(t * 1e9)) + (t >= 1.0 ? static_cast<int64_t>(year_s * 1e9) : 0);
  });
  std::vector<protocol::WheelCommandMessage> cmds;
  ReplayOptions o;
  o.commands = &cmds;
  o.stall_gap_s = 0.2;  // this capture's recorded commands are 0.1 s apart: no stall
  const ReplayResult r = replay_pcap(path, replay_config(), o);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.reanchored_gaps, 1);
  EXPECT_TRUE(r.stalls.empty());
  EXPECT_NEAR(r.skipped_gap_s, year_s, 1.0);
  EXPECT_NEAR(r.duration_s, 2.0, 0.01);
  EXPECT_NEAR(static_cast<double>(r.cycles), 2.0 * 200.0, 3.0);  // not a year of cycles
  EXPECT_FALSE(replay_data_error(r));
  // One run: no STOP at the re-anchored step.
  for (const ModeChange& m : r.mode_changes) EXPECT_NE(m.to, State::kStop) << m.reason << " at " << m.time_s;
  const auto warnings = replay_warnings(r, replay_config(), o);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("1 gaps in capture time longer than 5 s re-anchored"), std::string::npos) << warnings[0];
  std::string out;
  const std::string json = tmp_path("replay_gap.json");
  EXPECT_EQ(run_replay_tool(path, "--summary-json " + json, &out), 0) << out;
  EXPECT_NE(out.find("1 gaps re-anchored"), std::string::npos) << out;
  std::ifstream fj(json);
  const Json j = Json::parse(std::string((std::istreambuf_iterator<char>(fj)), {}));
  EXPECT_EQ(j["reanchored_gaps"], 1);
  EXPECT_NEAR(j["skipped_gap_s"].get<double>(), year_s, 1.0);

  // A 3 s silence under the 5 s bound is real time: stepped through, cycle by cycle.
  const std::string short_gap = tmp_path("replay_short_gap.pcap");
  write_capture(short_gap, 2.0, nullptr, 0.005, [](double t) {
    return static_cast<int64_t>(std::llround((t >= 1.0 ? t + 3.0 : t) * 1e9));
  });
  const ReplayResult s = replay_pcap(short_gap, replay_config(), ReplayOptions());
  EXPECT_EQ(s.reanchored_gaps, 0);
  EXPECT_NEAR(static_cast<double>(s.cycles), 5.0 * 200.0, 3.0);
}

// The capture clock steps 0.5 s back after 1 s: counted, reported, and the replay's time (the
// core's clock and the commands' sender times) never goes back.
TEST(Replay, BackwardsTimestampsAreCountedAndHeld) {
  const std::string path = tmp_path("replay_back.pcap");
  write_capture(path, 2.0, nullptr, 0.005, [](double t) {
    return static_cast<int64_t>(std::llround((t >= 1.0 ? t - 0.5 : t) * 1e9));
  });
  std::vector<protocol::WheelCommandMessage> cmds;
  ReplayOptions o;
  o.commands = &cmds;
  const ReplayResult r = replay_pcap(path, replay_config(), o);
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.backwards_timestamps, 1);
  EXPECT_NEAR(r.max_backwards_s, 0.499, 1e-6);  // from the last frame before, wheels at 0.999 s
  EXPECT_NEAR(r.duration_s, 2.0, 0.01);
  ASSERT_GT(cmds.size(), 300u);
  for (std::size_t i = 1; i < cmds.size(); ++i) ASSERT_GE(cmds[i].sender_time_ns, cmds[i - 1].sender_time_ns) << i;
  EXPECT_FALSE(replay_data_error(r));
  std::string out;
  EXPECT_EQ(run_replay_tool(path, "", &out), 0) << out;
  EXPECT_NE(out.find("1 backwards timestamps"), std::string::npos) << out;
  EXPECT_NE(out.find("warning: 1 frames stamped before the previous one"), std::string::npos) << out;
}

// A capture cut mid-record (a full disk, a killed tcpdump): the records before the cut are
// replayed and reported, with a warning, and the tool exits 65 (not 70, the regression code).
TEST(Replay, ACaptureCutShortKeepsItsResultsAndExits65) {
  const std::string path = tmp_path("replay_cut.pcap");
  write_capture(path, 1.0);
  struct stat st;
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  ASSERT_EQ(::truncate(path.c_str(), st.st_size - 20), 0);  // inside the last record
  const ReplayResult r = replay_pcap(path, replay_config(), ReplayOptions());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_TRUE(r.truncated);
  EXPECT_NE(r.truncation.find("truncated"), std::string::npos) << r.truncation;
  EXPECT_GT(r.wheel.accepted(), 900u);
  EXPECT_GT(r.cycles, 150);
  EXPECT_TRUE(replay_data_error(r));
  std::string out;
  EXPECT_EQ(run_replay_tool(path, "", &out), kExitDataErr) << out;
  EXPECT_NE(out.find("warning: capture cut short"), std::string::npos) << out;
  EXPECT_NE(out.find("wheel speeds:  accepted"), std::string::npos) << out;  // results printed
}

// Frames cut by the capture's snaplen (tcpdump -s 64 on larger frames): their datagrams are
// lost; they are counted as such, not as "other frames", and reported.
TEST(Replay, SnaplenCutFramesAreCountedAndReported) {
  const std::string path = tmp_path("replay_snap.pcap");
  {
    Capture cap(path);
    uint8_t buf[protocol::kMaxMessageSize];
    for (int k = 0; k < 200; ++k) {
      protocol::WheelSpeedsMessage wm;
      wm.sequence = static_cast<uint32_t>(k);
      wm.sender_time_ns = wm.sample_time_ns = 5000000000ULL + static_cast<uint64_t>(k) * 1000000ULL;
      const std::size_t n = protocol::encode(wm, buf, sizeof buf);
      const std::vector<uint8_t> f = frame(0x7F000001, kWheelPort, buf, n);
      cap.add_raw_ns(k * 1000000LL, f, k % 4 == 0 ? 50 : f.size());  // every 4th cut after 50 bytes
    }
  }
  const ReplayResult r = replay_pcap(path, replay_config(), ReplayOptions());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_EQ(r.snaplen_truncated, 50);
  EXPECT_EQ(r.not_udp, 0);
  EXPECT_EQ(static_cast<long>(r.wheel.accepted()), 150);
  std::string out;
  EXPECT_EQ(run_replay_tool(path, "", &out), 0) << out;
  EXPECT_NE(out.find("warning: 50 frames cut by the capture's snaplen"), std::string::npos) << out;
}

// A capture of another link type (802.11 here) or without a single UDP datagram replays nothing:
// a warning and 65, never a silent 0 with zero frames counted.
TEST(Replay, UnknownLinkTypeOrNoUdpIsADataError) {
  std::vector<uint8_t> arp(42, 0);
  arp[12] = 0x08;
  arp[13] = 0x06;
  const std::string wifi = tmp_path("replay_wifi.pcap");
  {
    Capture cap(wifi, DLT_IEEE802_11);
    for (int k = 0; k < 10; ++k) cap.add_raw_ns(k * 1000000LL, arp, arp.size());
  }
  const ReplayResult r = replay_pcap(wifi, replay_config(), ReplayOptions());
  ASSERT_TRUE(r.error.empty()) << r.error;
  EXPECT_FALSE(r.link_type_supported);
  EXPECT_EQ(r.link_type, DLT_IEEE802_11);
  EXPECT_EQ(r.frames, 10);
  EXPECT_TRUE(replay_data_error(r));
  std::string out;
  EXPECT_EQ(run_replay_tool(wifi, "", &out), kExitDataErr) << out;
  EXPECT_NE(out.find("warning: link type 105"), std::string::npos) << out;

  const std::string arp_only = tmp_path("replay_arp.pcap");
  {
    Capture cap(arp_only);
    for (int k = 0; k < 10; ++k) cap.add_raw_ns(k * 1000000LL, arp, arp.size());
  }
  const ReplayResult a = replay_pcap(arp_only, replay_config(), ReplayOptions());
  EXPECT_TRUE(a.link_type_supported);
  EXPECT_EQ(a.not_udp, 10);
  EXPECT_TRUE(replay_data_error(a));
  out.clear();
  EXPECT_EQ(run_replay_tool(arp_only, "", &out), kExitDataErr) << out;
  EXPECT_NE(out.find("warning: no UDP/IPv4 datagram in 10 frames"), std::string::npos) << out;
}

}  // namespace
}  // namespace skid
