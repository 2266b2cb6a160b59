// skid-nmpcd --check-config as a process: every unsafe or unusable setting that start-up would
// reject (or, worse, accept and then misbehave with: docs/daemon.md, "Configuration") exits 78
// and names its key, before any socket or loop exists. The config files are the shipped one
// with one overlay each (--config applied in order).
#include <gtest/gtest.h>

#include <cstdlib>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace {

const std::string kDaemon = std::string(SKID_BINARY_DIR) + "/bin/skid-nmpcd";
const std::string kShipped = std::string(SKID_SOURCE_DIR) + "/config/skid-nmpcd.yaml";

std::string tmp_path(const std::string& name) {
  return ::testing::TempDir() + "skid_check" + std::to_string(::getpid()) + "_" + name;
}

struct Outcome {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// Runs `cmd` (stdout and stderr) under timeout(1): a check that hangs fails the test, never the
// run.
Outcome run_command(const std::string& cmd) {
  Outcome o;
  FILE* p = ::popen(("timeout -s KILL 60 " + cmd + " 2>&1").c_str(), "r");
  if (!p) return o;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) o.output.append(buf.data(), n);
  const int status = ::pclose(p);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

// Runs the daemon with `args`. as_service_user: as an unprivileged user like the unit's (nobody via
// setpriv when this test
// runs as root), for the permission cases.
Outcome run_daemon(const std::string& args, bool as_service_user = false) {
  const std::string user =
      as_service_user && ::geteuid() == 0 ? "setpriv --reuid=65534 --regid=65534 --clear-groups " : "";
  return run_command(user + kDaemon + " " + args);
}

Outcome check_overlay(const std::string& name, const std::string& yaml,
                      const std::string& extra = "", bool as_service_user = false) {
  const std::string path = tmp_path(name + ".yaml");
  std::ofstream(path) << yaml;
  ::chmod(path.c_str(), 0644);  // readable by the service user
  Outcome o = run_daemon("--config " + kShipped + " --config " + path + " --check-config " + extra,
                         as_service_user);
  std::remove(path.c_str());
  return o;
}

TEST(CheckConfig, TheShippedConfigurationPasses) {
  const Outcome o = run_daemon("--config " + kShipped + " --check-config");
  EXPECT_EQ(o.exit_code, 0) << o.output;
}

struct BadCase {
  const char* name;
  const char* yaml;
  const char* key;  // the key the message must name (cross-checks: both)
  const char* other_key;
};

// Each of these was accepted once and then failed at start-up or misbehaved in operation.
const BadCase kBadCases[] = {
    {"octal_bind_address", "daemon: {bind_address: 010.0.0.1}\n", "daemon.bind_address", ""},
    {"octal_command_address", "daemon: {command_address: 127.0.0.01}\n",
     "daemon.command_address", ""},
    {"octal_allowed_sender", "daemon: {allowed_senders: [\"127.000.0.1\"]}\n",
     "allowed_senders", ""},
    {"decel_never_ends", "daemon: {decel_rad_s2: 1.0e-300}\n", "daemon.decel_rad_s2", "ocp.u_max"},
    {"decel_above_du", "daemon: {decel_rad_s2: 0.5}\n", "daemon.decel_rad_s2", "ocp.du"},
    {"wheel_limit_below_u_max", "daemon: {limits: {max_abs_wheel_speed_rad_s: 0.5}}\n",
     "daemon.limits.max_abs_wheel_speed_rad_s", "ocp.u_max"},
    {"command_limit_below_u_max", "daemon: {limits: {max_abs_command_rad_s: 0.8}}\n",
     "daemon.limits.max_abs_command_rad_s", "ocp.u_max"},
    {"sim_command_limit_below_u_max", "simulator: {limits: {max_abs_command_rad_s: 0.7}}\n",
     "simulator.limits.max_abs_command_rad_s", "ocp.u_max"},
    {"tol_huge", "solver: {tol: 1.0e+308}\n", "solver.tol", ""},
    {"qp_tol_huge", "solver: {rti: {qp_tol: 2.0}}\n", "solver.rti.qp_tol", ""},
    {"qp_tol_init_huge", "solver: {rti: {qp_tol_init: 1.0e+308}}\n", "solver.rti.qp_tol_init", ""},
    {"horizon_huge", "ocp: {horizon: 10000}\n", "ocp.horizon", ""},
    {"histogram_huge", "daemon: {histogram_max_us: 10000000}\n", "daemon.histogram_max_us", ""},
    {"wheel_timeout_long", "daemon: {wheel_timeout_s: 59}\n", "daemon.wheel_timeout_s", ""},
    {"wheel_timeout_just_above", "daemon: {wheel_timeout_s: 0.501}\n", "daemon.wheel_timeout_s",
     ""},
    {"pose_timeout_long", "daemon: {pose_timeout_s: 30}\n", "daemon.pose_timeout_s", ""},
    {"odometry_limit_long", "daemon: {odometry_limit_s: 600}\n", "daemon.odometry_limit_s", ""},
    {"failures_too_long", "daemon: {max_consecutive_failures: 5000}\n",
     "daemon.max_consecutive_failures", "control_rate_hz"},
#if SKID_WITH_IPOPT
    {"unknown_ipopt_option",
     "solver: {backend: ipopt, ipopt: {options: {no_such_option_xyz: \"1\"}}}\n",
     "solver.ipopt.options.no_such_option_xyz", ""},
#endif
};

class CheckConfigBad : public ::testing::TestWithParam<BadCase> {};

TEST_P(CheckConfigBad, ExitsConfigAndNamesTheKey) {
  const BadCase& c = GetParam();
  const Outcome o = check_overlay(c.name, c.yaml);
  EXPECT_EQ(o.exit_code, 78) << c.yaml << o.output;
  EXPECT_NE(o.output.find(c.key), std::string::npos) << o.output;
  if (*c.other_key) {
    EXPECT_NE(o.output.find(c.other_key), std::string::npos) << o.output;
  }
  EXPECT_EQ(o.output.find("configuration OK"), std::string::npos) << o.output;
}

INSTANTIATE_TEST_SUITE_P(Cases, CheckConfigBad, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& i) { return i.param.name; });

// The values at the bounds pass: the bounds reject the hazard, not the ordinary extremes.
TEST(CheckConfig, ValuesAtTheBoundsPass) {
  const Outcome o = check_overlay("at_bounds",
                                  "daemon: {wheel_timeout_s: 0.5, odometry_limit_s: 5.0, "
                                  "pose_timeout_s: 1.0, decel_rad_s2: 0.081, "
                                  "histogram_max_us: 1000000}\n"
                                  "solver: {tol: 1.0, rti: {qp_tol: 1.0}}\nocp: {horizon: 200}\n");
  EXPECT_EQ(o.exit_code, 0) << o.output;
}

// --check-bind binds as start-up does: a port already taken fails with 78 and names the key.
TEST(CheckConfig, CheckBindFailsOnAPortInUse) {
  // Hold a UDP port on 127.0.0.1 with a socket of this process.
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ASSERT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
  const int port = ntohs(a.sin_port);
  const std::string overlay =
      "daemon: {bind_address: 127.0.0.1, pose_port: " + std::to_string(port) + "}\n";
  const Outcome without = check_overlay("bind_plain", overlay);
  EXPECT_EQ(without.exit_code, 0) << "--check-config alone must not bind: " << without.output;
  const Outcome with = check_overlay("bind_taken", overlay, "--check-bind");
  EXPECT_EQ(with.exit_code, 78) << with.output;
  EXPECT_NE(with.output.find("daemon.pose_port"), std::string::npos) << with.output;
  ::close(fd);
}

// A port below 1024 needs CAP_NET_BIND_SERVICE, which the service user does not have.
TEST(CheckConfig, CheckBindFailsOnAPrivilegedPortForTheServiceUser) {
  // The service user must be able to read the checkout (a clone inside a 0700 folder is not).
  if (::geteuid() == 0 &&
      std::system(("setpriv --reuid=65534 --regid=65534 --clear-groups test -r " + kShipped).c_str()) != 0)
    GTEST_SKIP() << "the service user cannot read " << kShipped;
  const Outcome o = check_overlay("bind_low", "daemon: {pose_port: 600}\n", "--check-bind", true);
  EXPECT_EQ(o.exit_code, 78) << o.output;
  EXPECT_NE(o.output.find("daemon.pose_port"), std::string::npos) << o.output;
}

// A FIFO, /dev/zero or a directory named as the config or the trajectory: a clear error naming
// the file, never a read (a FIFO without writer would block, /dev/zero never ends). The
// timeout(1) in run_daemon turns a hang into exit -1.
class SpecialFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    fifo_ = tmp_path("fifo");
    ASSERT_EQ(::mkfifo(fifo_.c_str(), 0600), 0);
  }
  void TearDown() override { std::remove(fifo_.c_str()); }
  std::string fifo_;
};

TEST_F(SpecialFiles, AsTheConfigFileAreNoInput) {
  for (const std::string& f : {fifo_, std::string("/dev/zero"), ::testing::TempDir()}) {
    const Outcome o = run_daemon("--config " + f + " --check-config");
    EXPECT_EQ(o.exit_code, 66) << f << ": " << o.output;
    EXPECT_NE(o.output.find("not a regular file"), std::string::npos) << o.output;
    EXPECT_NE(o.output.find(f), std::string::npos) << o.output;
  }
}

TEST_F(SpecialFiles, AsTheTrajectoryFileAreAConfigError) {
  for (const std::string& f : {fifo_, std::string("/dev/zero")}) {
    const Outcome o = check_overlay("traj_special", "trajectory: {name: \"" + f + "\"}\n");
    EXPECT_EQ(o.exit_code, 78) << f << ": " << o.output;
    EXPECT_NE(o.output.find("not a regular file"), std::string::npos) << o.output;
    EXPECT_NE(o.output.find("trajectory"), std::string::npos) << o.output;
  }
}

TEST(CheckConfig, AMissingConfigFileIsNoInput) {
  const Outcome o = run_daemon("--config /nonexistent/skid.yaml --check-config");
  EXPECT_EQ(o.exit_code, 66) << o.output;
  EXPECT_NE(o.output.find("/nonexistent/skid.yaml"), std::string::npos) << o.output;
}

// Permission denied is "cannot read" too (66), not a configuration error.
TEST(CheckConfig, AnUnreadableConfigFileIsNoInput) {
  const std::string path = tmp_path("unreadable.yaml");
  std::ofstream(path) << "ocp: {horizon: 20}\n";
  ASSERT_EQ(::chmod(path.c_str(), 0), 0);
  const Outcome o = run_daemon("--config " + path + " --check-config", true);
  EXPECT_EQ(o.exit_code, 66) << o.output;
  EXPECT_NE(o.output.find("Permission denied"), std::string::npos) << o.output;
  std::remove(path.c_str());
}

TEST(CheckConfig, MultipleYamlDocumentsAreRejected) {
  const Outcome o = check_overlay("two_docs", "ocp: {horizon: 20}\n---\ndaemon: {wheel_timeout_s: 0.05}\n");
  EXPECT_EQ(o.exit_code, 78) << o.output;
  EXPECT_NE(o.output.find("one YAML document"), std::string::npos) << o.output;
}

// --- the authentication key file (daemon.auth / simulator.auth; docs/protocol.md) ------------
// A key others can read is no secret: the process refuses it with 78 (systemd does not retry)
// and the message names the key and the path.
class AuthKeyFile : public ::testing::Test {
 protected:
  std::string write_key(const std::string& name, std::size_t bytes, mode_t mode) {
    const std::string path = tmp_path(name);
    std::ofstream(path) << std::string(bytes, 'k');
    EXPECT_EQ(::chmod(path.c_str(), mode), 0);
    files_.push_back(path);
    return path;
  }
  Outcome check_key(const std::string& path, const std::string& binary = kDaemon,
                    const std::string& section = "daemon") {
    const std::string yaml = tmp_path("auth.yaml");
    std::ofstream(yaml) << section << ": {auth: {key_file: \"" << path << "\"}}\n";
    files_.push_back(yaml);
    const std::string shipped = binary == kDaemon
                                    ? kShipped
                                    : std::string(SKID_SOURCE_DIR) + "/config/skid-sim.yaml";
    return run_command(binary + " --config " + shipped + " --config " + yaml + " --check-config");
  }
  void TearDown() override {
    for (const auto& f : files_) std::remove(f.c_str());
  }
  std::vector<std::string> files_;
};

TEST_F(AuthKeyFile, AGroupOrWorldReadableKeyExits78NamingThePath) {
  const std::string sim = std::string(SKID_BINARY_DIR) + "/bin/skid-sim";
  for (mode_t mode : {0644, 0640, 0604, 0660}) {
    const std::string key = write_key("key_" + std::to_string(mode), 32, mode);
    const Outcome o = check_key(key);
    EXPECT_EQ(o.exit_code, 78) << std::oct << mode << ": " << o.output;
    EXPECT_NE(o.output.find("daemon.auth.key_file"), std::string::npos) << o.output;
    EXPECT_NE(o.output.find(key), std::string::npos) << o.output;
    EXPECT_NE(o.output.find("chmod 600"), std::string::npos) << o.output;
    const Outcome s = check_key(key, sim, "simulator");
    EXPECT_EQ(s.exit_code, 78) << std::oct << mode << ": " << s.output;
    EXPECT_NE(s.output.find("simulator.auth.key_file"), std::string::npos) << s.output;
  }
}

TEST_F(AuthKeyFile, AnOwnerOnlyKeyOfBoundedLengthPasses) {
  for (std::size_t bytes : {32u, 64u}) {
    const std::string key = write_key("key_ok" + std::to_string(bytes), bytes, 0600);
    const Outcome o = check_key(key);
    EXPECT_EQ(o.exit_code, 0) << bytes << ": " << o.output;
  }
  const Outcome off = check_key("");  // empty: authentication off
  EXPECT_EQ(off.exit_code, 0) << off.output;
}

TEST_F(AuthKeyFile, WrongLengthMissingLinkOrDirectoryExits78) {
  std::vector<std::string> bad = {write_key("key_short", 31, 0600), write_key("key_long", 65, 0600),
                                  tmp_path("key_missing")};
  const std::string link = tmp_path("key_link");
  ASSERT_EQ(::symlink(write_key("key_target", 32, 0600).c_str(), link.c_str()), 0);
  files_.push_back(link);
  bad.push_back(link);  // not followed: the link could point anywhere
  bad.push_back("/tmp");
  for (const std::string& key : bad) {
    const Outcome o = check_key(key);
    EXPECT_EQ(o.exit_code, 78) << key << ": " << o.output;
    EXPECT_NE(o.output.find(key), std::string::npos) << o.output;
  }
  const Outcome rel = check_key("relative.key");
  EXPECT_EQ(rel.exit_code, 78) << rel.output;
  EXPECT_NE(rel.output.find("absolute path"), std::string::npos) << rel.output;
}

}  // namespace
