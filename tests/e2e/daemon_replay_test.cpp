// skid-replay: a capture written with libpcap's pcap_dump (Ethernet/IPv4/UDP frames, as
// `tcpdump -i lo -w` writes them) from synthetic packets is replayed through the daemon's code.
#include <gtest/gtest.h>
#include <unistd.h>
#include <pcap/pcap.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <vector>

#include "daemon_io.hpp"
#include "replay.hpp"
#include "skid/protocol.hpp"

namespace skid {
namespace {

// Unique per process: two builds may run their tests at the same time.
std::string tmp_path(const std::string& name) {
  return ::testing::TempDir() + "skid" + std::to_string(::getpid()) + "_" + name;
}

constexpr int kPosePort = 47601, kWheelPort = 47602, kCmdPort = 47603;

// Ethernet + IPv4 + UDP around a payload.
std::vector<uint8_t> frame(uint32_t src_ip, uint16_t dst_port, const uint8_t* data, std::size_t n) {
  std::vector<uint8_t> f(14 + 20 + 8 + n, 0);
  f[12] = 0x08;  // ethertype IPv4
  uint8_t* ip = f.data() + 14;
  ip[0] = 0x45;
  const std::size_t total = 20 + 8 + n;
  ip[2] = static_cast<uint8_t>(total >> 8);
  ip[3] = static_cast<uint8_t>(total);
  ip[6] = 0x40;  // don't fragment
  ip[8] = 64;
  ip[9] = 17;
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

class Capture {
 public:
  explicit Capture(const std::string& path) {
    dead_ = pcap_open_dead_with_tstamp_precision(DLT_EN10MB, 65535, PCAP_TSTAMP_PRECISION_NANO);
    dump_ = pcap_dump_open(dead_, path.c_str());
  }
  ~Capture() { close(); }
  bool ok() const { return dump_ != nullptr; }
  void add(double t_s, uint32_t src_ip, uint16_t port, const uint8_t* data, std::size_t n) {
    add_raw(t_s, frame(src_ip, port, data, n));
  }
  void add_raw(double t_s, const std::vector<uint8_t>& f) {
    pcap_pkthdr h{};
    const int64_t ns = 1700000000LL * 1000000000LL + static_cast<int64_t>(t_s * 1e9);
    h.ts.tv_sec = ns / 1000000000LL;
    h.ts.tv_usec = ns % 1000000000LL;  // nanoseconds with this precision
    h.caplen = h.len = static_cast<bpf_u_int32>(f.size());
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

struct Written {
  long poses = 0, wheels = 0, bad_crc = 0, foreign = 0, commands = 0;
};

// 2 s of a platform standing at the reference start: wheels at 1 kHz, VSLAM at 20 Hz with 60 ms
// latency, some corrupted and foreign packets, the daemon's commands, and a non-IP frame.
Written write_capture(const std::string& path, double duration_s) {
  Capture cap(path);
  EXPECT_TRUE(cap.ok());
  Written w;
  uint8_t buf[protocol::kMaxMessageSize];
  const uint32_t local = 0x7F000001, other = 0x7F000002;
  const uint64_t clock0 = 5000000000ULL;  // the sender's clock, unrelated to the capture's
  for (int k = 0; k < static_cast<int>(duration_s * 1000); ++k) {
    const double t = 0.001 * k;
    const uint64_t now_ns = clock0 + static_cast<uint64_t>(k) * 1000000ULL;
    protocol::WheelSpeedsMessage wm;
    wm.sequence = static_cast<uint32_t>(k);
    wm.sender_time_ns = now_ns;
    wm.sample_time_ns = now_ns;
    wm.wheel_rad_s = {0.0, 0.0, 0.0, 0.0};
    std::size_t n = protocol::encode(wm, buf, sizeof buf);
    cap.add(t, local, kWheelPort, buf, n);
    ++w.wheels;
    if (k % 50 == 0 && k >= 60) {
      protocol::PoseMessage pm;
      pm.sequence = static_cast<uint32_t>(k / 50);
      pm.sender_time_ns = now_ns;
      pm.capture_time_ns = now_ns - 60000000ULL;
      n = protocol::encode(pm, buf, sizeof buf);
      cap.add(t + 0.0001, local, kPosePort, buf, n);
      ++w.poses;
      buf[30] ^= 0xFF;  // corrupted copy
      cap.add(t + 0.0002, local, kPosePort, buf, n);
      ++w.bad_crc;
      buf[30] ^= 0xFF;
      cap.add(t + 0.0003, other, kPosePort, buf, n);  // valid bytes, wrong sender
      ++w.foreign;
    }
    if (k % 100 == 0) {
      protocol::WheelCommandMessage cm;
      cm.sequence = static_cast<uint32_t>(k / 100);
      cm.mode = protocol::CommandMode::kHold;
      n = protocol::encode(cm, buf, sizeof buf);
      cap.add(t + 0.0004, local, kCmdPort, buf, n);
      ++w.commands;
    }
  }
  // An ARP frame: not IPv4, skipped.
  std::vector<uint8_t> arp(42, 0);
  arp[12] = 0x08;
  arp[13] = 0x06;
  cap.add_raw(duration_s - 0.0005, arp);
  return w;
}

SkidConfig replay_config() {
  SkidConfig c;
  c.daemon.control_rate_hz = 200.0;  // fewer solver calls: the test stays fast
  c.daemon.pose_port = kPosePort;
  c.daemon.wheel_port = kWheelPort;
  c.daemon.command_port = kCmdPort;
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
  EXPECT_FALSE(replay_pcap("/nonexistent.pcap", replay_config(), ReplayOptions()).error.empty());
  const std::string junk = tmp_path("junk.pcap");
  std::ofstream(junk) << "this is not a capture";
  EXPECT_FALSE(replay_pcap(junk, replay_config(), ReplayOptions()).error.empty());
}

TEST(Replay, TheToolPrintsCountsAndExitsZero) {
  const std::string path = tmp_path("replay_tool.pcap");
  const Written w = write_capture(path, 1.0);
  const std::string cfg = tmp_path("replay_tool.yaml");
  std::ofstream(cfg) << "daemon: {control_rate_hz: 200, pose_port: 47601, wheel_port: 47602, command_port: 47603}\n";
  const std::string cmd = std::string(SKID_BINARY_DIR) + "/tools/skid-replay " + path + " --config " + cfg +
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
  const std::string bad = std::string(SKID_BINARY_DIR) + "/tools/skid-replay /nonexistent.pcap --config " + cfg + " >/dev/null 2>&1";
  EXPECT_EQ(WEXITSTATUS(std::system(bad.c_str())), kExitNoInput);
}

}  // namespace
}  // namespace skid
