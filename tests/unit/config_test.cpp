// YAML configuration: defaults, shipped files, every key, and errors that name the key.
#include "app_config/app_config.hpp"
#include "skid/config.hpp"
#include "skid/names.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <set>
#include <type_traits>
#include <vector>
#include <filesystem>
#include <functional>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace skid {
namespace {

const std::string kSource = SKID_SOURCE_DIR;

// Every key of an AppConfig with its value as YAML text ("daemon.limits.max_abs_position_m"),
// from the params structs' own field walk (for_each_field, the one list the reader, the
// unknown-key check and --print-config use). The key set is checked against the shipped files
// (which document every key, and no more) below.
using FieldText = std::map<std::string, std::string>;
FieldText fields(const AppConfig& c) {
  FieldText d;
  for (const auto& [key, value] : config_entries(c)) d[key] = value;
  return d;
}

// Leaf keys of a YAML document: scalars and lists; solver.ipopt.options is one key (a map of
// Ipopt option names).
void yaml_keys(const YAML::Node& n, const std::string& prefix, std::set<std::string>* out) {
  for (const auto& kv : n) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap() && key != "solver.ipopt.options")
      yaml_keys(kv.second, key + ".", out);
    else
      out->insert(key);
  }
}
std::set<std::string> yaml_keys(const YAML::Node& n) {
  std::set<std::string> k;
  yaml_keys(n, "", &k);
  return k;
}
std::set<std::string> field_keys() {
  std::set<std::string> k;
  for (const auto& [key, v] : fields(AppConfig())) k.insert(key);
  return k;
}
std::set<std::string> shipped_keys() {
  std::set<std::string> k = yaml_keys(YAML::LoadFile(kSource + "/config/skid-nmpcd.yaml"));
  const std::set<std::string> sim = yaml_keys(YAML::LoadFile(kSource + "/config/skid-sim.yaml"));
  k.insert(sim.begin(), sim.end());
  return k;
}

// Applies `yaml` to the defaults; returns the error ("" on success).
std::string apply_error(const std::string& yaml, AppConfig* out = nullptr) {
  AppConfig c;
  std::string error;
  const bool ok = apply_config_yaml(yaml, &c, &error);
  if (out) *out = c;
  if (ok) return "";
  EXPECT_FALSE(error.empty()) << "failure without a message for:\n" << yaml;
  return error.empty() ? "?" : error;
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(Config, DefaultsValidate) {
  AppConfig c;
  std::string error;
  EXPECT_TRUE(validate(c, &error)) << error;
  EXPECT_TRUE(validate(c.daemon, &error)) << error;
  EXPECT_TRUE(validate(c.simulator, &error)) << error;
  EXPECT_TRUE(c.sim.IsValid(&error)) << error;
}

TEST(Config, EmptyDocumentChangesNothing) {
  AppConfig c;
  c.ocp.horizon = 17;
  std::string error;
  ASSERT_TRUE(apply_config_yaml("", &c, &error)) << error;
  ASSERT_TRUE(apply_config_yaml("# only a comment\n", &c, &error)) << error;
  ASSERT_TRUE(apply_config_yaml("daemon:\n", &c, &error)) << error;  // empty section
  EXPECT_EQ(c.ocp.horizon, 17);
}

TEST(Config, ShippedFilesLoadAndMatchOnLoopback) {
  AppConfig d, s;
  std::string error;
  ASSERT_TRUE(apply_config_file(kSource + "/config/skid-nmpcd.yaml", &d, &error)) << error;
  ASSERT_TRUE(apply_config_file(kSource + "/config/skid-sim.yaml", &s, &error)) << error;
  // The simulator sends where the daemon listens, and listens where the daemon sends.
  EXPECT_EQ(s.simulator.pose_address, d.daemon.bind_address);
  EXPECT_EQ(s.simulator.wheel_address, d.daemon.bind_address);
  EXPECT_EQ(s.simulator.pose_port, d.daemon.pose_port);
  EXPECT_EQ(s.simulator.wheel_port, d.daemon.wheel_port);
  EXPECT_EQ(s.simulator.command_port, d.daemon.command_port);
  EXPECT_EQ(s.simulator.bind_address, d.daemon.command_address);
  EXPECT_EQ(d.daemon.bind_address, "127.0.0.1");
  // Each accepts the other's (loopback) address.
  ASSERT_EQ(d.daemon.allowed_senders.size(), 1u);
  EXPECT_EQ(d.daemon.allowed_senders[0], "127.0.0.1");
  ASSERT_EQ(s.simulator.allowed_senders.size(), 1u);
  EXPECT_EQ(s.simulator.allowed_senders[0], "127.0.0.1");
  // Same trajectory on both sides.
  EXPECT_EQ(s.trajectory.name, d.trajectory.name);
  EXPECT_EQ(s.trajectory.lemniscate.period_s, d.trajectory.lemniscate.period_s);
  EXPECT_EQ(s.trajectory.circle.diameter_m, d.trajectory.circle.diameter_m);
  EXPECT_EQ(s.trajectory.multi_laps, d.trajectory.multi_laps);
  // Both files on top of each other still validate (one config for skid-eval).
  ASSERT_TRUE(apply_config_file(kSource + "/config/skid-sim.yaml", &d, &error)) << error;
}

// The shipped files are documented defaults: they agree with the code's defaults.
TEST(Config, ShippedFilesRestateTheBuiltInDefaults) {
  const AppConfig def;
  AppConfig d, s;
  std::string error;
  ASSERT_TRUE(apply_config_file(kSource + "/config/skid-nmpcd.yaml", &d, &error)) << error;
  ASSERT_TRUE(apply_config_file(kSource + "/config/skid-sim.yaml", &s, &error)) << error;
  EXPECT_EQ(d.platform.wheel_radius_m, def.platform.wheel_radius_m);
  EXPECT_EQ(d.platform.half_track_m, def.platform.half_track_m);
  EXPECT_EQ(d.ocp.horizon, def.ocp.horizon);
  EXPECT_EQ(d.ocp.stage_dt_s, def.ocp.stage_dt_s);
  EXPECT_EQ(d.ocp.q_pose, def.ocp.q_pose);
  EXPECT_EQ(d.ocp.q_rate, def.ocp.q_rate);
  EXPECT_EQ(d.ocp.u_min, def.ocp.u_min);
  EXPECT_EQ(d.ocp.du_max, def.ocp.du_max);
  EXPECT_EQ(d.ocp.x_min, def.ocp.x_min);
  EXPECT_EQ(d.solver.common.max_iter, def.solver.common.max_iter);
  EXPECT_EQ(d.solver.common.tol, def.solver.common.tol);
  EXPECT_EQ(d.estimator.history_s, def.estimator.history_s);
  EXPECT_EQ(d.daemon.pose_timeout_s, def.daemon.pose_timeout_s);
  EXPECT_EQ(d.daemon.wheel_timeout_s, def.daemon.wheel_timeout_s);
  EXPECT_EQ(d.daemon.command_port, def.daemon.command_port);
  EXPECT_EQ(d.daemon.decel_rad_s2, def.daemon.decel_rad_s2);
  EXPECT_EQ(s.plant.drive_time_constant_s, def.plant.drive_time_constant_s);
  EXPECT_EQ(s.plant.vslam_latency_s, def.plant.vslam_latency_s);
  EXPECT_EQ(s.plant.vel_integral_limit_rad_s, def.plant.vel_integral_limit_rad_s);
  EXPECT_EQ(s.plant.seed, def.plant.seed);
  EXPECT_EQ(s.simulator.command_timeout_s, def.simulator.command_timeout_s);
  EXPECT_EQ(s.simulator.wheel_rate_hz, def.simulator.wheel_rate_hz);
  EXPECT_EQ(s.trajectory.lemniscate.half_length_m, def.trajectory.lemniscate.half_length_m);
  // Every key each file sets, not only the ones above.
  const FieldText want = fields(def);
  for (const auto& [file, got] : {std::pair{"skid-nmpcd.yaml", fields(d)}, std::pair{"skid-sim.yaml", fields(s)}}) {
    const std::set<std::string> keys = yaml_keys(YAML::LoadFile(kSource + "/config/" + file));
    EXPECT_GT(keys.size(), 20u) << file;
    for (const std::string& k : keys) {
      ASSERT_EQ(want.count(k), 1u) << file << ": " << k << " is not a field";
      EXPECT_EQ(got.at(k), want.at(k)) << file << ": " << k;
    }
  }
}

// The two shipped files together document every field of the configuration, and no more.
TEST(Config, ShippedFilesDocumentEveryField) {
  const std::set<std::string> shipped = shipped_keys(), known = field_keys();
  for (const std::string& k : known) EXPECT_EQ(shipped.count(k), 1u) << k << " not in config/*.yaml";
  for (const std::string& k : shipped) EXPECT_EQ(known.count(k), 1u) << k << " is not a field";
  EXPECT_GT(known.size(), 100u);
}

// Every key of every section, each set to a value different from its default.
TEST(Config, EveryKeyParses) {
  // plant.vslam_error_file must name a file that is there: validation reads it.
  const std::string yaml = R"(
platform:
  wheel_radius_m: 0.6
  half_track_m: 1.0
  half_wheelbase_m: 1.4
  dead_zone_rad_s: 0.06
  dead_zone_width_rad_s: 0.02
ocp:
  horizon: 20
  stage_dt_s: 0.05
  integrator: rk4
  q_pose: [1, 2, 3]
  q_rate: [4, 5, 6]
  r_effort: [0.3, 0.4]
  q_pose_terminal: [7, 8, 9]
  q_rate_terminal: [1.5, 2.5, 3.5]
  effort: absolute
  u_min: [0.15, 0.12]
  u_max: [0.7, 0.75]
  du_min: [-0.3, -0.25]
  du_max: [0.3, 0.35]
  x_min: [-100, -200, -.inf]
  x_max: [100, 200, .inf]
drive:
  direction: bidirectional
  align_heading_rad: 0.25
solver:
  backend: ipopt
  tol: 1e-5
  max_iter_init: 100
  max_iter: 2
  rti:
    qp_max_iter: 40
    qp_tol: 1e-9
    qp_tol_init: 1e-11
  ipopt:
    hessian: gauss-newton
    options: {mu_init: 1e-6, linear_solver: mumps, print_level: 3}
  threading: async
  async: {max_plan_age_s: 0.03, delay_quantile: 0.5, max_delay_s: 0.004, fifo_priority: 50,
          cpu_affinity: 0}
estimator:
  history_s: 3.0
  wheel_rate_hz: 500
  max_odometry_gap_s: 0.1
  position_noise_m: 0.02
  heading_noise_rad: 0.005
  adapt_fix_noise: false
  speed_noise_m_per_sqrt_s: 0.01
  yaw_rate_noise_rad_per_sqrt_s: 0.004
  gate_chi2: 20.0
  max_rejected_in_row: 10
  adapt: false
  radius_scale_walk_per_sqrt_s: 0.003
  icr_expansion_walk_per_sqrt_s: 0.02
  lateral_slip_walk_per_sqrt_s: 0.006
  fix_bias_position_tau_s: 7
  fix_bias_position_std_m: 0.02
  fix_bias_heading_tau_s: 30
  fix_bias_heading_std_rad: 0.03
plant:
  wheel_radius_m: 0.52
  half_track_m: 0.97
  drive_time_constant_s: 0.2
  drive_dead_zone_rad_s: 0.07
  drive_max_speed_rad_s: 1.5
  drive_max_accel_rad_s2: 3.0
  loop_rate_hz: 2000
  vel_kp: 3.0
  vel_ki: 9.0
  vel_feedforward: 0.9
  vel_integral_limit_rad_s: 0.2
  dead_zone_compensation_rad_s: 0.03
  icr_expansion: 1.2
  lateral_slip_gain: 0.06
  longitudinal_slip: 0.02
  wheel_speed_noise_rad_s: 0.004
  vslam_rate_hz: 25
  vslam_position_noise_m: 0.02
  vslam_heading_noise_rad: 0.004
  vslam_latency_s: 0.08
  vslam_dropout_probability: 0.05
)" + std::string("  vslam_error_file: ") + kSource + "/config/vslam-errors/fr2_desk_orb.csv\n" + R"(
  vslam_error_scale: 2.5
  seed: 18446744073709551615
sim:
  control_rate_hz: 500
  duration_s: 30
  initial_offset: [0.1, -0.2, 0.05]
trajectory:
  name: circle
  circle: {diameter_m: 10, speed_mps: 0.2, laps: 2.5, center_m: [1, 5], ramp_s: 6}
  lemniscate: {half_length_m: 8, half_width_m: 4, period_s: 200, laps: 2, ramp_s: 5}
  multi_laps: 4
  feasibility: reject
  rest_ends: keep
  cruise_speed_mps: 0.3
daemon:
  bind_address: 0.0.0.0
  pose_port: 5001
  wheel_port: 5002
  command_address: 192.168.1.10
  command_port: 5003
  allowed_senders: [10.0.0.2, 10.0.0.3]
  control_rate_hz: 500
  pose_timeout_s: 0.3
  odometry_limit_s: 2.0
  wheel_timeout_s: 0.03
  max_consecutive_failures: 20
  recovery_hold_s: 0.7
  decel_rad_s2: 0.1
  wheel_predict_s: 0.02
  max_path_error_m: 0.7
  max_path_heading_error_rad: 0.8
  path_error_persist_s: 0.3
  start: {max_position_error_m: 0.4, max_heading_error_rad: 0.3, join: nearest}
  recovery: {clock: catch_up}
  sequence_restart_timeout_s: 0.8
  min_pose_quality: 0.3
  limits: {max_abs_position_m: 500, max_abs_heading_rad: 100, max_abs_wheel_speed_rad_s: 10,
           max_abs_command_rad_s: 2}
  realtime: {fifo_priority: 60, cpu_affinity: 1, lock_memory: false}
  status: {interval_s: 2.0, log_level: debug, log_file: /tmp/skid.log, warn_throttle_s: 5}
  histogram_max_us: 20000
  max_send_failures: 7
  receive_buffer_bytes: 65536
  auth: {key_file: /etc/skid-nmpc/datagram.key}
simulator:
  bind_address: 10.0.0.5
  command_port: 6003
  pose_address: 10.0.0.6
  pose_port: 6001
  wheel_address: 10.0.0.7
  wheel_port: 6002
  allowed_senders: []
  wheel_rate_hz: 500
  command_timeout_s: 0.1
  brake_decel_rad_s2: 2.0
  duration_s: 60
  sequence_restart_timeout_s: 0.9
  limits: {max_abs_position_m: 600, max_abs_heading_rad: 200, max_abs_wheel_speed_rad_s: 20,
           max_abs_command_rad_s: 3}
  realtime: {fifo_priority: 70, cpu_affinity: 0, lock_memory: true}
  status: {interval_s: 3.0, log_level: warn, log_file: sim.log, warn_throttle_s: 2}
  auth: {key_file: /run/skid/sim.key}
mission:
  autostart: true
operator:
  enabled: false
  listen: 0.0.0.0:50052
  lease_timeout_s: 3.5
  on_lease_lost: stop
  require_lease: true
  max_points: 5000
  tls_cert_file: /etc/skid-nmpc/operator.crt
  tls_key_file: /etc/skid-nmpc/operator.key
  token_file: /etc/skid-nmpc/operator.token
)";
  AppConfig c;
  ASSERT_EQ(apply_error(yaml, &c), "");
  // The listing of this configuration (skid-nmpcd --print-config, a reload's comparison) names
  // every key of the document, and loads back to the same configuration key for key.
  const ConfigEntries listed = config_entries(c);
  std::set<std::string> listed_keys;
  for (const auto& kv : listed) listed_keys.insert(kv.first);
  EXPECT_EQ(listed_keys, yaml_keys(YAML::Load(yaml)));
  EXPECT_EQ(listed_keys.size(), listed.size()) << "a key listed twice";
  AppConfig back;
  ASSERT_EQ(apply_error(config_yaml_text(listed), &back), "") << config_yaml_text(listed);
  EXPECT_EQ(config_entries(back), listed);

  EXPECT_EQ(c.platform.wheel_radius_m, 0.6);
  EXPECT_EQ(c.platform.half_track_m, 1.0);
  EXPECT_EQ(c.platform.half_wheelbase_m, 1.4);
  EXPECT_EQ(c.platform.dead_zone_rad_s, 0.06);
  EXPECT_EQ(c.platform.dead_zone_width_rad_s, 0.02);

  EXPECT_EQ(c.ocp.horizon, 20);
  EXPECT_EQ(c.ocp.stage_dt_s, 0.05);
  EXPECT_EQ(c.ocp.integrator, Integrator::kRk4);
  EXPECT_EQ(c.ocp.q_pose, Vec3(1, 2, 3));
  EXPECT_EQ(c.ocp.q_rate, Vec3(4, 5, 6));
  EXPECT_EQ(c.ocp.r_effort, Vec2(0.3, 0.4));
  EXPECT_EQ(c.ocp.q_pose_terminal, Vec3(7, 8, 9));
  EXPECT_EQ(c.ocp.q_rate_terminal, Vec3(1.5, 2.5, 3.5));
  EXPECT_EQ(c.ocp.effort, EffortTerm::kAbsolute);
  EXPECT_EQ(c.ocp.direction, DriveDirection::kBidirectional);
  EXPECT_EQ(c.ocp.align_heading_rad, 0.25);
  EXPECT_EQ(c.ocp.u_min, Vec2(0.15, 0.12));
  EXPECT_EQ(c.ocp.u_max, Vec2(0.7, 0.75));
  EXPECT_EQ(c.ocp.du_min, Vec2(-0.3, -0.25));
  EXPECT_EQ(c.ocp.du_max, Vec2(0.3, 0.35));
  EXPECT_EQ(c.ocp.x_min[1], -200.0);
  EXPECT_TRUE(std::isinf(c.ocp.x_min[2]) && c.ocp.x_min[2] < 0);
  EXPECT_EQ(c.ocp.x_max[0], 100.0);
  EXPECT_TRUE(std::isinf(c.ocp.x_max[2]) && c.ocp.x_max[2] > 0);

  EXPECT_EQ(c.solver.backend, SolverBackend::kIpopt);
  EXPECT_EQ(c.solver.ipopt.hessian, HessianMode::kGaussNewton);
  EXPECT_EQ(c.solver.common.tol, 1e-5);
  EXPECT_EQ(c.solver.common.max_iter_init, 100);
  EXPECT_EQ(c.solver.common.max_iter, 2);
  EXPECT_EQ(c.solver.rti.qp_max_iter, 40);
  EXPECT_EQ(c.solver.rti.qp_tol, 1e-9);
  EXPECT_EQ(c.solver.rti.qp_tol_init, 1e-11);
  ASSERT_EQ(c.solver.ipopt.options.size(), 3u);
  EXPECT_EQ(c.solver.ipopt.options.at("mu_init"), "1e-6");
  EXPECT_EQ(c.solver.ipopt.options.at("linear_solver"), "mumps");
  EXPECT_EQ(c.solver.ipopt.options.at("print_level"), "3");
  EXPECT_EQ(c.solver.threading, SolverThreading::kAsync);
  EXPECT_EQ(c.solver.async.max_plan_age_s, 0.03);
  EXPECT_EQ(c.solver.async.delay_quantile, 0.5);
  EXPECT_EQ(c.solver.async.max_delay_s, 0.004);
  EXPECT_EQ(c.solver.async.fifo_priority, 50);
  EXPECT_EQ(c.solver.async.cpu_affinity, 0);

  EXPECT_EQ(c.estimator.history_s, 3.0);
  EXPECT_EQ(c.estimator.wheel_rate_hz, 500);
  EXPECT_EQ(c.estimator.max_odometry_gap_s, 0.1);

  const PlantParams& p = c.plant;
  EXPECT_EQ(p.wheel_radius_m, 0.52);
  EXPECT_EQ(p.half_track_m, 0.97);
  EXPECT_EQ(p.drive_time_constant_s, 0.2);
  EXPECT_EQ(p.drive_dead_zone_rad_s, 0.07);
  EXPECT_EQ(p.drive_max_speed_rad_s, 1.5);
  EXPECT_EQ(p.drive_max_accel_rad_s2, 3.0);
  EXPECT_EQ(p.loop_rate_hz, 2000.0);
  EXPECT_EQ(p.vel_kp, 3.0);
  EXPECT_EQ(p.vel_ki, 9.0);
  EXPECT_EQ(p.vel_feedforward, 0.9);
  EXPECT_EQ(p.vel_integral_limit_rad_s, 0.2);
  EXPECT_EQ(p.dead_zone_compensation_rad_s, 0.03);
  EXPECT_EQ(p.icr_expansion, 1.2);
  EXPECT_EQ(p.lateral_slip_gain, 0.06);
  EXPECT_EQ(p.longitudinal_slip, 0.02);
  EXPECT_EQ(p.wheel_speed_noise_rad_s, 0.004);
  EXPECT_EQ(p.vslam_rate_hz, 25.0);
  EXPECT_EQ(p.vslam_position_noise_m, 0.02);
  EXPECT_EQ(p.vslam_heading_noise_rad, 0.004);
  EXPECT_EQ(p.vslam_latency_s, 0.08);
  EXPECT_EQ(p.vslam_dropout_probability, 0.05);
  EXPECT_EQ(p.vslam_error_file, kSource + "/config/vslam-errors/fr2_desk_orb.csv");
  EXPECT_EQ(p.vslam_error_scale, 2.5);
  EXPECT_EQ(p.seed, 18446744073709551615ull);  // the full u64 range survives

  EXPECT_EQ(c.sim.control_rate_hz, 500.0);
  EXPECT_EQ(c.sim.duration_s, 30.0);
  EXPECT_EQ(c.sim.initial_offset, Pose(0.1, -0.2, 0.05));

  const TrajectoryConfig& t = c.trajectory;
  EXPECT_EQ(t.name, "circle");
  EXPECT_EQ(t.circle.diameter_m, 10.0);
  EXPECT_EQ(t.circle.speed_mps, 0.2);
  EXPECT_EQ(t.circle.laps, 2.5);
  EXPECT_EQ(t.circle.center_m, Vec2(1, 5));
  EXPECT_EQ(t.circle.ramp_s, 6.0);
  EXPECT_EQ(t.lemniscate.half_length_m, 8.0);
  EXPECT_EQ(t.lemniscate.half_width_m, 4.0);
  EXPECT_EQ(t.lemniscate.period_s, 200.0);
  EXPECT_EQ(t.lemniscate.laps, 2);
  EXPECT_EQ(t.lemniscate.ramp_s, 5.0);
  EXPECT_EQ(t.multi_laps, 4);
  EXPECT_EQ(t.feasibility, FeasibilityPolicy::kReject);
  EXPECT_EQ(t.rest_ends, RestEnds::kKeep);
  EXPECT_EQ(t.cruise_speed_mps, 0.3);

  const DaemonParams& d = c.daemon;
  EXPECT_EQ(d.bind_address, "0.0.0.0");
  EXPECT_EQ(d.pose_port, 5001);
  EXPECT_EQ(d.wheel_port, 5002);
  EXPECT_EQ(d.command_address, "192.168.1.10");
  EXPECT_EQ(d.command_port, 5003);
  EXPECT_EQ(d.allowed_senders, (std::vector<std::string>{"10.0.0.2", "10.0.0.3"}));
  EXPECT_EQ(d.control_rate_hz, 500.0);
  EXPECT_EQ(d.pose_timeout_s, 0.3);
  EXPECT_EQ(d.odometry_limit_s, 2.0);
  EXPECT_EQ(d.wheel_timeout_s, 0.03);
  EXPECT_EQ(d.max_consecutive_failures, 20);
  EXPECT_EQ(d.recovery_hold_s, 0.7);
  EXPECT_EQ(d.recovery.clock, RecoveryClock::kCatchUp);
  EXPECT_EQ(d.decel_rad_s2, 0.1);
  EXPECT_EQ(d.sequence_restart_timeout_s, 0.8);
  EXPECT_EQ(d.min_pose_quality, 0.3);
  EXPECT_EQ(d.limits.max_abs_position_m, 500.0);
  EXPECT_EQ(d.limits.max_abs_heading_rad, 100.0);
  EXPECT_EQ(d.limits.max_abs_wheel_speed_rad_s, 10.0);
  EXPECT_EQ(d.limits.max_abs_command_rad_s, 2.0);
  EXPECT_EQ(d.realtime.fifo_priority, 60);
  EXPECT_EQ(d.realtime.cpu_affinity, 1);
  EXPECT_FALSE(d.realtime.lock_memory);
  EXPECT_EQ(d.status.interval_s, 2.0);
  EXPECT_EQ(d.status.log_level, "debug");
  EXPECT_EQ(d.status.log_file, "/tmp/skid.log");
  EXPECT_EQ(d.status.warn_throttle_s, 5.0);
  EXPECT_EQ(d.histogram_max_us, 20000);
  EXPECT_EQ(d.max_send_failures, 7);
  EXPECT_EQ(d.receive_buffer_bytes, 65536);
  EXPECT_EQ(d.auth.key_file, "/etc/skid-nmpc/datagram.key");

  const SimProcessParams& s = c.simulator;
  EXPECT_EQ(s.bind_address, "10.0.0.5");
  EXPECT_EQ(s.command_port, 6003);
  EXPECT_EQ(s.pose_address, "10.0.0.6");
  EXPECT_EQ(s.pose_port, 6001);
  EXPECT_EQ(s.wheel_address, "10.0.0.7");
  EXPECT_EQ(s.wheel_port, 6002);
  EXPECT_TRUE(s.allowed_senders.empty());
  EXPECT_EQ(s.wheel_rate_hz, 500.0);
  EXPECT_EQ(s.command_timeout_s, 0.1);
  EXPECT_EQ(s.brake_decel_rad_s2, 2.0);
  EXPECT_EQ(s.duration_s, 60.0);
  EXPECT_EQ(s.sequence_restart_timeout_s, 0.9);
  EXPECT_EQ(s.limits.max_abs_position_m, 600.0);
  EXPECT_EQ(s.limits.max_abs_heading_rad, 200.0);
  EXPECT_EQ(s.limits.max_abs_wheel_speed_rad_s, 20.0);
  EXPECT_EQ(s.limits.max_abs_command_rad_s, 3.0);
  EXPECT_EQ(s.realtime.fifo_priority, 70);
  EXPECT_EQ(s.realtime.cpu_affinity, 0);
  EXPECT_TRUE(s.realtime.lock_memory);
  EXPECT_EQ(s.status.interval_s, 3.0);
  EXPECT_EQ(s.status.log_level, "warn");
  EXPECT_EQ(s.status.log_file, "sim.log");
  EXPECT_EQ(s.status.warn_throttle_s, 2.0);
  EXPECT_EQ(s.auth.key_file, "/run/skid/sim.key");
  EXPECT_EQ(c.estimator.position_noise_m, 0.02);
  EXPECT_EQ(c.estimator.heading_noise_rad, 0.005);
  EXPECT_EQ(c.estimator.adapt_fix_noise, false);
  EXPECT_EQ(c.estimator.speed_noise_m_per_sqrt_s, 0.01);
  EXPECT_EQ(c.estimator.yaw_rate_noise_rad_per_sqrt_s, 0.004);
  EXPECT_EQ(c.estimator.gate_chi2, 20.0);
  EXPECT_EQ(c.estimator.max_rejected_in_row, 10);
  EXPECT_EQ(c.estimator.adapt, false);
  EXPECT_EQ(c.estimator.radius_scale_walk_per_sqrt_s, 0.003);
  EXPECT_EQ(c.estimator.icr_expansion_walk_per_sqrt_s, 0.02);
  EXPECT_EQ(c.estimator.lateral_slip_walk_per_sqrt_s, 0.006);
  EXPECT_EQ(c.estimator.fix_bias_position_tau_s, 7.0);
  EXPECT_EQ(c.estimator.fix_bias_heading_tau_s, 30.0);
  EXPECT_EQ(c.estimator.fix_bias_position_std_m, 0.02);
  EXPECT_EQ(c.estimator.fix_bias_heading_std_rad, 0.03);

  // The document above names every field (the key set of the shipped files), each with a value
  // that differs from its default.
  EXPECT_EQ(yaml_keys(YAML::Load(yaml)), shipped_keys());
  const FieldText def = fields(AppConfig()), got = fields(c);
  for (const auto& [k, v] : got) EXPECT_NE(v, def.at(k)) << k << " left at its default";
}

TEST(Config, MissingKeysKeepTheirValuesAcrossOverlays) {
  AppConfig c;
  std::string error;
  ASSERT_TRUE(apply_config_yaml("ocp: {horizon: 25}\nsolver: {ipopt: {options: {a: '1'}}}", &c,
                                &error))
      << error;
  ASSERT_TRUE(apply_config_yaml("ocp: {stage_dt_s: 0.2}\nsolver: {ipopt: {options: {b: x}}}", &c,
                                &error))
      << error;
  EXPECT_EQ(c.ocp.horizon, 25);    // from the first overlay
  EXPECT_EQ(c.ocp.stage_dt_s, 0.2);
  EXPECT_EQ(c.ocp.q_pose, AppConfig().ocp.q_pose);  // never mentioned: default
  EXPECT_EQ(c.solver.ipopt.options.size(), 2u);      // options merge by name
  EXPECT_EQ(c.daemon.pose_port, AppConfig().daemon.pose_port);
  // A failing overlay changes nothing, not even the keys before the bad one.
  EXPECT_FALSE(apply_config_yaml("ocp: {horizon: 12, stage_dt_s: -1}", &c, &error));
  EXPECT_EQ(c.ocp.horizon, 25);
  EXPECT_EQ(c.ocp.stage_dt_s, 0.2);
}

TEST(Config, UnknownKeysNameTheFullKey) {
  EXPECT_EQ(apply_error("ocp:\n  horizn: 30\n"),
            "unknown key 'ocp.horizn' (did you mean 'ocp.horizon'?)");
  EXPECT_EQ(apply_error("daemon: {realtime: {fifo_prio: 3}}"),
            "unknown key 'daemon.realtime.fifo_prio' (did you mean 'daemon.realtime.fifo_priority'?)");
  EXPECT_EQ(apply_error("controler: {}"), "unknown key 'controler'");
  EXPECT_EQ(apply_error("trajectory: {circle: {radius_m: 6}}"),
            "unknown key 'trajectory.circle.radius_m'");
  EXPECT_TRUE(contains(apply_error("simulator: {pose_prt: 1}"), "'simulator.pose_prt'"));
  EXPECT_EQ(apply_error("ocp:\n  horizon: 30\n  horizon: 40\n"), "duplicate key 'ocp.horizon'");
}

// Every section rejects a key it does not know, naming its full path: the sections are the
// mappings of the shipped files (which list every key: ConfigKeys.*) and every prefix of a field's
// path, so a new section is covered without a new case. A mapping that is one field (a map of
// free names: solver.ipopt.options) is a value, not a section.
TEST(Config, EverySectionRejectsAnUnknownKey) {
  const std::set<std::string> leaves = field_keys();
  std::set<std::string> sections = {""};
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n,
                                                                        const std::string& path) {
    sections.insert(path);
    for (const auto& kv : n) {
      const std::string key = (path.empty() ? "" : path + ".") + kv.first.as<std::string>();
      if (kv.second.IsMap() && !leaves.count(key)) walk(kv.second, key);
    }
  };
  walk(YAML::LoadFile(kSource + "/config/skid-nmpcd.yaml"), "");
  walk(YAML::LoadFile(kSource + "/config/skid-sim.yaml"), "");
  for (const std::string& key : leaves)
    for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1))
      sections.insert(key.substr(0, dot));
  EXPECT_GT(sections.size(), 20u);  // the root, 10 top-level sections and their subsections
  const std::string unknown = "zz_not_a_key";  // far from every key: no "did you mean"
  for (const std::string& section : sections) {
    // section "a.b" -> "a: {b: {zz_not_a_key: 1}}"
    std::string yaml = unknown + ": 1";
    std::vector<std::string> parts;
    std::istringstream names(section);
    for (std::string part; std::getline(names, part, '.');) parts.push_back(part);
    for (auto it = parts.rbegin(); it != parts.rend(); ++it) yaml = *it + ": {" + yaml + "}";
    const std::string path = section.empty() ? unknown : section + "." + unknown;
    EXPECT_EQ(apply_error(yaml), "unknown key '" + path + "'") << yaml;
  }
}

// The keys 0.1 renamed or moved are unknown keys like any other (no shims: the keys are the
// structs' walk, nothing else).
TEST(Config, RetiredKeysAreUnknownKeys) {
  const std::pair<const char*, const char*> retired[] = {
      {"solver: {hessian: exact}", "solver.hessian"},
      {"solver: {qp_max_iter: 3}", "solver.qp_max_iter"},
      {"solver: {qp_tol: 1e-6}", "solver.qp_tol"},
      {"solver: {qp_tol_init: 1e-8}", "solver.qp_tol_init"},
      {"solver: {ipopt_options: {a: b}}", "solver.ipopt_options"},
      {"estimator: {fix_gain: 0.2}", "estimator.fix_gain"},
      {"daemon: {max_consecutive_fallbacks: 20}", "daemon.max_consecutive_fallbacks"},
  };
  for (const auto& [yaml, key] : retired) {
    const std::string e = apply_error(yaml);
    EXPECT_EQ(e.rfind(std::string("unknown key '") + key + "'", 0), 0u) << yaml << ": " << e;
  }
  EXPECT_EQ(apply_error("solver: {rti: {qp_tl: 1}}"), "unknown key 'solver.rti.qp_tl' (did you mean 'solver.rti.qp_tol'?)");
  AppConfig c;
  EXPECT_EQ(apply_error("daemon: {max_consecutive_failures: 20}", &c), "");
  EXPECT_EQ(c.daemon.max_consecutive_failures, 20);
}

TEST(Config, TypeErrorsNameTheKey) {
  EXPECT_EQ(apply_error("ocp: {horizon: thirty}"), "ocp.horizon: expected an integer, got 'thirty'");
  EXPECT_EQ(apply_error("ocp: {horizon: 30.5}"), "ocp.horizon: expected an integer, got '30.5'");
  EXPECT_EQ(apply_error("ocp: {stage_dt_s: [1]}"), "ocp.stage_dt_s: expected a number, got a list");
  EXPECT_EQ(apply_error("ocp: {stage_dt_s: }"),
            "ocp.stage_dt_s: expected a number, got an empty value");
  EXPECT_EQ(apply_error("ocp: {q_pose: [1, 2]}"),
            "ocp.q_pose: expected a list of 3 numbers, got 2 items");
  EXPECT_EQ(apply_error("ocp: {u_max: [0.8, fast]}"),
            "ocp.u_max[1]: expected a number, got 'fast'");
  EXPECT_EQ(apply_error("ocp: {integrator: rk45}"),
            "ocp.integrator: expected one of euler | rk4, got 'rk45'");
  EXPECT_EQ(apply_error("solver: {ipopt: {hessian: bfgs}}"),
            "solver.ipopt.hessian: expected one of limited-memory | exact | gauss-newton, got 'bfgs'");
  EXPECT_EQ(apply_error("solver: {backend: acados}"),
            "solver.backend: expected one of ipopt | rti, got 'acados'");
  EXPECT_EQ(apply_error("ocp: {effort: both}"),
            "ocp.effort: expected one of absolute | deviation, got 'both'");
  EXPECT_EQ(apply_error("daemon: {realtime: {lock_memory: maybe}}"),
            "daemon.realtime.lock_memory: expected true or false, got 'maybe'");
  EXPECT_EQ(apply_error("plant: {seed: -1}"),
            "plant.seed: expected a non-negative integer, got '-1'");
  EXPECT_EQ(apply_error("daemon: {allowed_senders: 127.0.0.1}"),
            "daemon.allowed_senders: expected a list, got '127.0.0.1'");
  EXPECT_EQ(apply_error("daemon: {bind_address: [1, 2]}"),
            "daemon.bind_address: expected text, got a list");
  EXPECT_EQ(apply_error("solver: {ipopt: {options: [a, b]}}"),
            "solver.ipopt.options: expected a mapping of name: value, got a list");
  EXPECT_EQ(apply_error("ocp: 5"), "ocp: expected a mapping of keys, got '5'");
  EXPECT_EQ(apply_error("daemon: {pose_port: 99999999999}"),
            "daemon.pose_port: expected an integer, got '99999999999'");
}

TEST(Config, CoreConfigHasNoProcessSections) {
  // The core reads its own sections only; the applications add "daemon" and "simulator".
  SkidConfig core;
  std::string error;
  EXPECT_TRUE(apply_config_yaml("ocp: {horizon: 12}", &core, &error)) << error;
  EXPECT_EQ(core.ocp.horizon, 12);
  EXPECT_FALSE(apply_config_yaml("daemon: {pose_port: 40000}", &core, &error));
  EXPECT_EQ(error, "unknown key 'daemon'");
  AppConfig app;
  EXPECT_TRUE(apply_config_yaml("daemon: {pose_port: 40000}", &app, &error)) << error;
  EXPECT_EQ(app.daemon.pose_port, 40000);
  // The safety part is the daemon section's own fields, not a copy.
  const SafetyParams& safety = app.daemon;
  EXPECT_EQ(safety.max_consecutive_failures, 50);
}

// Every name of an enum's table parses back to its value, in config files too; an unknown name
// lists every valid one.
template <typename E>
void expect_round_trip(const char* yaml_key, E AppConfig::*unused = nullptr) {
  (void)unused;
  const std::vector<std::string> names = enum_names<E>();
  ASSERT_FALSE(names.empty());
  for (const std::string& n : names) {
    E v{};
    ASSERT_TRUE(parse_enum(n, &v)) << n;
    EXPECT_EQ(enum_name(v), n);
  }
  E v{};
  EXPECT_FALSE(parse_enum("no-such-name", &v));
  // "a.b.c" and a value -> "a: {b: {c: value}}".
  const auto doc = [&](const std::string& value) {
    std::string path(yaml_key), open, close;
    for (std::size_t dot; (dot = path.find('.')) != std::string::npos; path = path.substr(dot + 1)) {
      open += path.substr(0, dot) + ": {";
      close += "}";
    }
    return open + path + ": " + value + close;
  };
  for (const std::string& n : names) EXPECT_EQ(apply_error(doc(n)), "") << n;
  std::string all;
  for (const std::string& n : names) all += (all.empty() ? "" : " | ") + n;
  EXPECT_EQ(apply_error(doc("no-such-name")),
            std::string(yaml_key) + ": expected one of " + all + ", got 'no-such-name'");
}

// drive.direction sets the lower wheel bound (OcpParams::u_lower) and is checked with the
// bounds: forward only never turns a wheel backwards, bidirectional needs u_max > 0.
TEST(Config, DriveDirectionSetsTheLowerWheelBoundAndIsChecked) {
  SkidConfig c;
  EXPECT_EQ(c.ocp.direction, DriveDirection::kForwardOnly);  // the paper, the default
  EXPECT_EQ(c.ocp.u_lower(), c.ocp.u_min);
  std::string error;
  ASSERT_TRUE(apply_config_yaml("drive: {direction: bidirectional}", &c, &error)) << error;
  EXPECT_EQ(c.ocp.u_lower(), Vec2(-0.8, -0.8));
  EXPECT_EQ(apply_error("ocp: {u_min: [-0.1, 0.1]}"),
            "ocp.u_min[0]: must be >= 0 with drive.direction forward_only, got -0.1");
  EXPECT_EQ(apply_error("drive: {direction: bidirectional}\nocp: {u_min: [0.1, -0.5], u_max: [0.8, -0.2]}"),
            "ocp.u_max[1]: must be > 0 with drive.direction bidirectional, got -0.2");
  EXPECT_EQ(apply_error("drive: {direction: bidirectional}\nocp: {u_min: [-0.1, 0.1]}"), "");
  EXPECT_EQ(apply_error("drive: {direction: backwards}"),
            "drive.direction: expected one of forward_only | bidirectional, got 'backwards'");
  EXPECT_EQ(apply_error("drive: {speed: 1}"), "unknown key 'drive.speed'");
}

// drive.align_heading_rad: the heading error a bidirectional start turns in place to before its
// trajectory clock runs (StartAlignment); in (0, pi], pi never waits.
TEST(Config, DriveAlignHeadingIsARangeUpToPi) {
  SkidConfig c;
  EXPECT_EQ(c.ocp.align_heading_rad, 0.1);
  EXPECT_EQ(apply_error("drive: {align_heading_rad: 3.14159}"), "");
  EXPECT_EQ(apply_error("drive: {align_heading_rad: 0}"),
            "drive.align_heading_rad: must be in (0, 3.141592654], got 0");
  EXPECT_EQ(apply_error("drive: {align_heading_rad: 3.2}"),
            "drive.align_heading_rad: must be in (0, 3.141592654], got 3.2");
  EXPECT_EQ(apply_error("drive: {align_heading_rad: .nan}"),
            "drive.align_heading_rad: must be in (0, 3.141592654], got nan");
}

TEST(Config, EnumNamesRoundTrip) {
  expect_round_trip<Integrator>("ocp.integrator");
  expect_round_trip<EffortTerm>("ocp.effort");
  expect_round_trip<DriveDirection>("drive.direction");
  expect_round_trip<FeasibilityPolicy>("trajectory.feasibility");
  expect_round_trip<SolverBackend>("solver.backend");
  expect_round_trip<HessianMode>("solver.ipopt.hessian");
  EXPECT_STREQ(enum_name(SolverBackend::kRti), "rti");
  EXPECT_STREQ(enum_name(HessianMode::kGaussNewton), "gauss-newton");
  EXPECT_EQ(enum_names_list<Integrator>(), "euler | rk4");
}

TEST(Config, EnumNamesOfLogsAndMessages) {
  for (SolveStatus s : {SolveStatus::kConverged, SolveStatus::kIterationLimit,
                        SolveStatus::kFailed, SolveStatus::kNonFinite}) {
    SolveStatus back{};
    ASSERT_TRUE(parse_enum(to_string(s), &back)) << to_string(s);
    EXPECT_EQ(back, s);
  }
  for (protocol::CommandMode m : {protocol::CommandMode::kRun, protocol::CommandMode::kHold,
                                  protocol::CommandMode::kStop}) {
    protocol::CommandMode back{};
    ASSERT_TRUE(parse_enum(protocol::to_string(m), &back));
    EXPECT_EQ(back, m);
  }
  for (int i = 0; i < protocol::kNumRejectReasons; ++i) {
    const auto r = static_cast<protocol::RejectReason>(i);
    protocol::RejectReason back{};
    ASSERT_TRUE(parse_enum(protocol::to_string(r), &back)) << i;
    EXPECT_EQ(back, r);
  }
  EXPECT_STREQ(protocol::to_string(protocol::RejectReason::kCount), "unknown");
  EXPECT_STREQ(protocol::to_string(protocol::MessageType::kWheelCommand), "wheel_command");
}

TEST(Config, OutOfRangeNamesTheKeyAndTheBound) {
  EXPECT_EQ(apply_error("daemon: {pose_port: 70000}"),
            "daemon.pose_port: must be in [1, 65535], got 70000");
  EXPECT_EQ(apply_error("simulator: {command_port: 0}"),
            "simulator.command_port: must be in [1, 65535], got 0");
  EXPECT_EQ(apply_error("daemon: {wheel_port: 47601}"),
            "daemon.wheel_port: must be different from daemon.pose_port, got 47601");
  EXPECT_EQ(apply_error("daemon: {command_port: 47602}"),
            "daemon.command_port: must be different from daemon.wheel_port, got 47602");
  // A remote command destination may reuse an input port number.
  EXPECT_EQ(apply_error("daemon: {command_address: 192.168.0.20, command_port: 47602}"), "");
  EXPECT_EQ(apply_error("daemon: {bind_address: localhost}"),
            "daemon.bind_address: must be an IPv4 address like 127.0.0.1, got 'localhost'");
  EXPECT_EQ(apply_error("daemon: {allowed_senders: [127.0.0.1, 10.0.0.256]}"),
            "daemon.allowed_senders[1]: must be an IP address with an optional port (10.0.0.5, 10.0.0.5:5000, "
            "[::1]:5000), got '10.0.0.256'");
  EXPECT_EQ(apply_error("daemon: {control_rate_hz: 0}"),
            "daemon.control_rate_hz: must be in (0, 10000], got 0");
  EXPECT_EQ(apply_error("daemon: {pose_timeout_s: -1}"),
            "daemon.pose_timeout_s: must be in (0, 1], got -1");
  EXPECT_EQ(apply_error("daemon: {max_send_failures: 0}"),
            "daemon.max_send_failures: must be in [1, 1000000], got 0");
  EXPECT_EQ(apply_error("daemon: {receive_buffer_bytes: 100}"),
            "daemon.receive_buffer_bytes: must be in [4096, 268435456], got 100");
  EXPECT_EQ(apply_error("daemon: {receive_buffer_bytes: 0}"), "");
  EXPECT_EQ(apply_error("daemon: {max_consecutive_failures: 0}"),
            "daemon.max_consecutive_failures: must be in [1, 1000000], got 0");
  EXPECT_EQ(apply_error("daemon: {realtime: {fifo_priority: 100}}"),
            "daemon.realtime.fifo_priority: must be in [0, 99], got 100");
  EXPECT_EQ(apply_error("simulator: {realtime: {cpu_affinity: -2}}"),
            "simulator.realtime.cpu_affinity: must be in [-1, 1023], got -2");
  EXPECT_EQ(apply_error("daemon: {status: {log_level: loud}}"),
            "daemon.status.log_level: must be one of trace | debug | info | warn | error | off, "
            "got 'loud'");
  EXPECT_EQ(apply_error("daemon: {limits: {max_abs_wheel_speed_rad_s: 0}}"),
            "daemon.limits.max_abs_wheel_speed_rad_s: must be finite and > 0, got 0");
  EXPECT_EQ(apply_error("daemon: {min_pose_quality: 1.5}"),
            "daemon.min_pose_quality: must be in [0, 1], got 1.5");
  EXPECT_EQ(apply_error("simulator: {command_timeout_s: .nan}"),
            "simulator.command_timeout_s: must be in (0, 60], got nan");
  EXPECT_EQ(apply_error("sim: {control_rate_hz: -5}"),
            "sim.control_rate_hz: must be in (0, 100000], got -5");
  EXPECT_EQ(apply_error("sim: {initial_offset: [0, .inf, 0]}"),
            "sim.initial_offset[1]: must be finite, got inf");
  EXPECT_EQ(apply_error("trajectory: {multi_laps: 0}"),
            "trajectory.multi_laps: must be in [1, 1000000], got 0");
  EXPECT_EQ(apply_error("trajectory: {circle: {diameter_m: -12}}"),
            "trajectory.circle.diameter_m: must be finite and > 0, got -12");
  EXPECT_EQ(apply_error("daemon: {wheel_timeout_s: 0.0005}"),
            "daemon.wheel_timeout_s: must be >= one control period (0.001 s), got 0.0005");
  EXPECT_EQ(apply_error("solver: {rti: {qp_tol_init: -1}}").rfind("solver.rti.qp_tol_init: must be finite and > 0", 0), 0u);
  EXPECT_EQ(apply_error("solver: {rti: {qp_tol: .nan}}").rfind("solver.rti.qp_tol: must be finite and > 0", 0), 0u);
}

// The owners' IsValid messages come through with the section's key.
TEST(Config, SectionChecksOfTheOwnersNameTheKey) {
  EXPECT_TRUE(contains(apply_error("ocp: {horizon: 1}"), "ocp.horizon")) << apply_error("ocp: {horizon: 1}");
  const std::string u = apply_error("ocp: {u_max: [0.8, 0.05]}");
  EXPECT_TRUE(contains(u, "ocp.u_max[1]")) << u;
  const std::string s = apply_error("solver: {tol: 0}");
  EXPECT_TRUE(contains(s, "solver.tol")) << s;
  const std::string e = apply_error("estimator: {max_odometry_gap_s: 0}");
  EXPECT_TRUE(contains(e, "estimator.max_odometry_gap_s")) << e;
  const std::string p = apply_error("plant: {drive_time_constant_s: -1}");
  EXPECT_TRUE(contains(p, "plant.drive_time_constant_s")) << p;
  const std::string m = apply_error("platform: {wheel_radius_m: 0}");
  EXPECT_TRUE(contains(m, "platform.wheel_radius_m")) << m;
}

TEST(Config, CrossChecksBetweenSections) {
  EXPECT_EQ(apply_error("estimator: {history_s: 0.05}"),
            "estimator.history_s: must be > plant.vslam_latency_s (0.06 s) to compensate the "
            "latency, got 0.05");
  // Same check from the other side: the latency grows past the history.
  EXPECT_TRUE(contains(apply_error("plant: {vslam_latency_s: 2.5}"), "estimator.history_s"));
  // (wheel_timeout_s <= 0.1 and >= one period and 1 s of failures: the slowest rate left.)
  EXPECT_EQ(apply_error("daemon: {control_rate_hz: 10, wheel_timeout_s: 0.1, "
                        "max_consecutive_failures: 10}"),
            "daemon.control_rate_hz: must be > 1 / ocp.stage_dt_s (10 Hz), got 10");
  EXPECT_EQ(apply_error("sim: {control_rate_hz: 2000}"),
            "sim.control_rate_hz: must be <= plant.loop_rate_hz (1000 Hz), got 2000");
  EXPECT_EQ(apply_error("daemon: {pose_timeout_s: 0.04}"),
            "daemon.pose_timeout_s: must be > one VSLAM period 1 / plant.vslam_rate_hz (0.05 s), "
            "got 0.04");
  EXPECT_EQ(apply_error("daemon: {decel_rad_s2: 0.5}"),
            "daemon.decel_rad_s2: must be <= the smallest ocp.du_min / ocp.du_max magnitude (0.2), "
            "got 0.5");
  // DECEL from ocp.u_max ends within 10 s; 1e-300 never ended.
  EXPECT_EQ(apply_error("daemon: {decel_rad_s2: 1.0e-300}"),
            "daemon.decel_rad_s2: must be >= ocp.u_max / 10 s (0.08), so that DECEL ends within "
            "10 s, got 1e-300");
  EXPECT_EQ(apply_error("daemon: {limits: {max_abs_wheel_speed_rad_s: 0.8}}"),
            "daemon.limits.max_abs_wheel_speed_rad_s: must be > ocp.u_max (0.8), got 0.8");
  EXPECT_EQ(apply_error("ocp: {u_max: [1.5, 1.5]}\nsimulator: {limits: {max_abs_command_rad_s: 1}}"),
            "simulator.limits.max_abs_command_rad_s: must be > ocp.u_max (1.5), got 1");
  EXPECT_EQ(apply_error("solver: {tol: 1.5}"), "solver.tol: must be in (0, 1], got 1.5");
  EXPECT_EQ(apply_error("ocp: {horizon: 201}"), "ocp.horizon: must be in [2, 200], got 201");
  EXPECT_EQ(apply_error("daemon: {max_consecutive_failures: 1001}"),
            "daemon.max_consecutive_failures: must be <= 1 s of cycles at control_rate_hz (1000), "
            "got 1001");
  EXPECT_EQ(apply_error("daemon: {decel_rad_s2: 0.5}\nocp: {du_min: [-0.6, -0.6], "
                        "du_max: [0.6, 0.6]}"),
            "");
}

// solver.threading and solver.async (docs/daemon.md, "Solver threading").
TEST(Config, SolverThreadingKeys) {
  AppConfig c;
  EXPECT_EQ(c.solver.threading, SolverThreading::kSync);  // the behaviour before the key
  std::string err;
  ASSERT_TRUE(apply_config_yaml("solver: {threading: async, async: {max_plan_age_s: 0.03, "
                                "delay_quantile: 0.5, max_delay_s: 0.004, fifo_priority: 60, "
                                "cpu_affinity: 1}}",
                                &c, &err))
      << err;
  EXPECT_EQ(c.solver.threading, SolverThreading::kAsync);
  EXPECT_EQ(c.solver.async.max_plan_age_s, 0.03);
  EXPECT_EQ(c.solver.async.delay_quantile, 0.5);
  EXPECT_EQ(c.solver.async.max_delay_s, 0.004);
  EXPECT_EQ(c.solver.async.fifo_priority, 60);
  EXPECT_EQ(c.solver.async.cpu_affinity, 1);
  EXPECT_EQ(apply_error("solver: {threading: parallel}"),
            "solver.threading: expected one of sync | async, got 'parallel'");
  EXPECT_EQ(apply_error("solver: {async: {max_plan_age_s: 0}}"),
            "solver.async.max_plan_age_s: must be in (0, 1], got 0");
  EXPECT_EQ(apply_error("solver: {async: {delay_quantile: 1.5}}"),
            "solver.async.delay_quantile: must be in [0, 1], got 1.5");
  EXPECT_EQ(apply_error("solver: {async: {max_delay_s: -0.001}}"),
            "solver.async.max_delay_s: must be in [0, 1], got -0.001");
  EXPECT_EQ(apply_error("solver: {async: {fifo_priority: 100}}"),
            "solver.async.fifo_priority: must be in [0, 99], got 100");
  EXPECT_EQ(apply_error("solver: {async: {cpu_affinity: -2}}"),
            "solver.async.cpu_affinity: must be in [-1, 1023], got -2");
  EXPECT_EQ(apply_error("solver: {async: {max_plan_of_age_s: 1}}"),
            "unknown key 'solver.async.max_plan_of_age_s'");
  // Cross-checks with the daemon's period, the OCP stage and the loop's real-time settings, in
  // async mode only (in sync mode the keys are unused, and a lower loop priority is fine).
  EXPECT_EQ(apply_error("solver: {async: {max_plan_age_s: 0.0015}}"), "");
  const std::string async = "solver: {threading: async, ";
  EXPECT_EQ(apply_error(async + "async: {max_plan_age_s: 0.0015}}"),
            "solver.async.max_plan_age_s: must be in [0.002, 0.1], got 0.0015");
  EXPECT_EQ(apply_error(async + "async: {max_plan_age_s: 0.2}}"),
            "solver.async.max_plan_age_s: must be in [0.002, 0.1], got 0.2");
  EXPECT_EQ(apply_error(async + "async: {max_plan_age_s: 0.005, max_delay_s: 0.006}}"),
            "solver.async.max_delay_s: must be <= solver.async.max_plan_age_s (0.005 s), got 0.006");
  EXPECT_EQ(apply_error(async + "async: {fifo_priority: 80}}"),
            "solver.async.fifo_priority: must be < daemon.realtime.fifo_priority (80): the command "
            "loop preempts the solver, got 80");
  EXPECT_EQ(apply_error(async + "async: {fifo_priority: 90}}\ndaemon: {realtime: {fifo_priority: 0}}"), "");
  EXPECT_EQ(apply_error(async + "async: {cpu_affinity: 1}}\ndaemon: {realtime: {cpu_affinity: 1}}"),
            "solver.async.cpu_affinity: must be different from daemon.realtime.cpu_affinity (1), got 1");
}

TEST(Config, FilesNameThePath) {
  AppConfig c;
  std::string error;
  const std::string missing = "/nonexistent/dir/skid.yaml";
  EXPECT_FALSE(apply_config_file(missing, &c, &error));
  EXPECT_EQ(error, missing + ": cannot open: No such file or directory");

  const std::string bad = std::string(SKID_BINARY_DIR) + "/config_test_bad.yaml";
  {
    std::FILE* f = std::fopen(bad.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("ocp:\n  horizon: 30\n  horizn: 3\n", f);
    std::fclose(f);
  }
  EXPECT_FALSE(apply_config_file(bad, &c, &error));
  EXPECT_EQ(error, bad + ": unknown key 'ocp.horizn' (did you mean 'ocp.horizon'?)");
  std::remove(bad.c_str());
}

TEST(Config, SyntaxErrorsGiveTheLine) {
  const std::string e = apply_error("ocp:\n  horizon: 30\n  q_pose: [1, 2\n");
  EXPECT_TRUE(contains(e, "YAML syntax error at line")) << e;
  EXPECT_EQ(apply_error("- a\n- b\n"),
            "config: expected a mapping of sections (platform, ocp, ...) at the top");
}

// yaml-cpp's Load reads the first document only: the settings after a "---" would be ignored
// without a word (a second document with a safety value meant to override the first).
TEST(Config, MultipleDocumentsAreRejected) {
  AppConfig c;
  std::string error;
  EXPECT_FALSE(apply_config_yaml("ocp: {horizon: 20}\n---\ndaemon: {wheel_timeout_s: 0.05}\n",
                                 &c, &error));
  EXPECT_TRUE(contains(error, "one YAML document, got 2")) << error;
  EXPECT_EQ(c.ocp.horizon, AppConfig().ocp.horizon);  // all or nothing
  // One document with its optional start and end markers is fine.
  EXPECT_TRUE(apply_config_yaml("---\nocp: {horizon: 20}\n...\n", &c, &error)) << error;
  EXPECT_EQ(c.ocp.horizon, 20);
}

// Binary garbage in a value or a key is echoed escaped (\xNN), never as raw bytes that move a
// terminal's cursor or forge a journal line; a key that is no text is named by its place.
TEST(Config, RejectionsEchoNoRawBytes) {
  const auto raw_free = [](const std::string& e) {
    for (char ch : e)
      if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) return false;
    return true;
  };
  AppConfig c;
  std::string error;
  EXPECT_FALSE(apply_config_yaml("ocp: {horizon: \"1\\e[2J\\x07\"}\n", &c, &error));
  EXPECT_TRUE(contains(error, "ocp.horizon: expected an integer, got '1\\x1b[2J\\x07'")) << error;
  EXPECT_TRUE(raw_free(error)) << error;
  EXPECT_FALSE(apply_config_yaml("daemon: {\"\\e]0;title\\x07\": 1}\n", &c, &error));
  EXPECT_TRUE(contains(error, "unknown key 'daemon.\\x1b]0;title\\x07'")) << error;
  EXPECT_TRUE(raw_free(error)) << error;
  EXPECT_FALSE(apply_config_yaml("sim:\n  ? [a, b]\n  : 1\n", &c, &error));
  EXPECT_TRUE(contains(error, "sim: keys must be text, got a list as a key")) << error;
}

// Mutated copies of the shipped file: each either loads or fails with a message; never throws.
TEST(Config, MutatedFilesNeverCrash) {
  std::ifstream in(kSource + "/config/skid-nmpcd.yaml");
  ASSERT_TRUE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string base = ss.str();
  std::mt19937 rng(3);
  const std::string alphabet = "abc019.-:[]{},# \n'\"";
  std::uniform_int_distribution<std::size_t> pos(0, base.size() - 1), ch(0, alphabet.size() - 1);
  int failed = 0;
  for (int i = 0; i < 300; ++i) {
    std::string text = base;
    for (int k = 0; k < 3; ++k) text[pos(rng)] = alphabet[ch(rng)];
    AppConfig c;
    std::string error;
    bool ok = false;
    EXPECT_NO_THROW(ok = apply_config_yaml(text, &c, &error));
    if (!ok) {
      ++failed;
      EXPECT_FALSE(error.empty());
    }
  }
  EXPECT_GT(failed, 0);  // the mutations did reach the checks
}

TEST(Config, Ipv4Addresses) {
  EXPECT_TRUE(is_ipv4_address("127.0.0.1"));
  EXPECT_TRUE(is_ipv4_address("0.0.0.0"));
  EXPECT_TRUE(is_ipv4_address("255.255.255.255"));
  EXPECT_FALSE(is_ipv4_address(""));
  EXPECT_FALSE(is_ipv4_address("256.0.0.1"));
  EXPECT_FALSE(is_ipv4_address("1.2.3"));
  EXPECT_FALSE(is_ipv4_address("1.2.3.4.5"));
  EXPECT_FALSE(is_ipv4_address("1.2.3.4 "));
  EXPECT_FALSE(is_ipv4_address("1..3.4"));
  EXPECT_FALSE(is_ipv4_address("0001.2.3.4"));
  EXPECT_FALSE(is_ipv4_address("::1"));
}

TEST(MakeTrajectory, EveryRegisteredNameBuildsFromTheConfig) {
  for (const TrajectoryType& type : trajectory_types()) {
    AppConfig c;
    ASSERT_EQ(apply_error(std::string("trajectory: {name: ") + type.name + "}", &c), "");
    std::string error;
    auto t = make_trajectory(c.trajectory, &error);
    ASSERT_NE(t, nullptr) << type.name << ": " << error;
    EXPECT_GT(t->duration_s(), 0.0);
  }
}

TEST(MakeTrajectory, NamesAndFiles) {
  std::string error;
  TrajectoryConfig t;
  t.name = "circle";
  t.circle.diameter_m = 10.0;
  auto circle = make_trajectory(t, &error);
  ASSERT_NE(circle, nullptr) << error;
  EXPECT_EQ(circle->name(), "circle");
  // The configured diameter is used: every point between the ramps is 5 m from the centre.
  const double mid = 0.5 * circle->duration_s();
  const ReferenceSample s = circle->sample(mid);
  EXPECT_NEAR(std::hypot(s.pose[0] - t.circle.center_m[0], s.pose[1] - t.circle.center_m[1]), 5.0,
              1e-6);

  t.name = "lemniscate";
  auto one = make_trajectory(t, &error);
  ASSERT_NE(one, nullptr) << error;
  t.name = "multi-lemniscate";
  t.multi_laps = 3;
  auto three = make_trajectory(t, &error);
  ASSERT_NE(three, nullptr) << error;
  EXPECT_EQ(three->name(), "multi-lemniscate");
  EXPECT_GT(three->duration_s(), 2.5 * one->duration_s());

  t.name = kSource + "/config/trajectories/bump.csv";
  auto file = make_trajectory(t, &error);
  ASSERT_NE(file, nullptr) << error;
  EXPECT_GT(file->duration_s(), 0.0);

  t.name = "/nonexistent/path.csv";
  EXPECT_EQ(make_trajectory(t, &error), nullptr);
  EXPECT_TRUE(contains(error, "/nonexistent/path.csv")) << error;

  t.name = "circle";
  t.circle.speed_mps = 0.0;
  EXPECT_EQ(make_trajectory(t, &error), nullptr);
  EXPECT_TRUE(contains(error, "trajectory.circle.speed_mps")) << error;
}

// --- trajectory.name file paths in config files: relative to the file's folder ---------------

namespace fs = std::filesystem;

// A fresh folder under the build tree for one test; removed on destruction.
class TempTree {
 public:
  explicit TempTree(const std::string& tag)
      : root_(fs::path(SKID_BINARY_DIR) /
              ("config_test_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  ~TempTree() {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }
  const fs::path& root() const { return root_; }
  // Writes `text` to root/rel (folders created); returns the path.
  fs::path write(const std::string& rel, const std::string& text) const {
    const fs::path p = root_ / rel;
    fs::create_directories(p.parent_path());
    std::ofstream out(p, std::ios::binary);
    out << text;
    EXPECT_TRUE(out.good()) << p;
    return p;
  }

 private:
  fs::path root_;
};

// Applies the YAML as a file at tree/rel to the defaults; returns trajectory.name.
std::string name_from_file(const TempTree& tree, const std::string& rel, const std::string& yaml) {
  const fs::path cfg = tree.write(rel, yaml);
  AppConfig c;
  std::string error;
  EXPECT_TRUE(apply_config_file(cfg.string(), &c, &error)) << error;
  return c.trajectory.name;
}

TEST(ConfigFile, RelativeTrajectoryNameIsFromTheFilesFolder) {
  TempTree tree("relname");
  const fs::path etc = tree.root() / "etc" / "skid-nmpc";
  EXPECT_EQ(name_from_file(tree, "etc/skid-nmpc/a.yaml", "trajectory: {name: path.csv}\n"),
            (etc / "path.csv").string());
  EXPECT_EQ(name_from_file(tree, "etc/skid-nmpc/b.yaml", "trajectory:\n  name: traj/lap.tum\n"),
            (etc / "traj" / "lap.tum").string());
  // Joined, not normalised: ".." keeps its file-system meaning when a folder is a symlink.
  EXPECT_EQ(name_from_file(tree, "etc/skid-nmpc/c.yaml", "trajectory: {name: sub/../x.csv}\n"),
            (etc / "sub" / ".." / "x.csv").string());
  EXPECT_EQ(name_from_file(tree, "etc/skid-nmpc/e.yaml", "trajectory: {name: ../up.csv}\n"),
            (etc / ".." / "up.csv").string());
}

TEST(ConfigFile, AbsoluteAndBuiltInTrajectoryNamesAreUnchanged) {
  TempTree tree("absname");
  EXPECT_EQ(name_from_file(tree, "cfg/a.yaml", "trajectory: {name: /srv/traj/path.csv}\n"),
            "/srv/traj/path.csv");
  EXPECT_EQ(name_from_file(tree, "cfg/b.yaml", "trajectory: {name: /srv/traj/../x.csv}\n"),
            "/srv/traj/../x.csv");  // absolute: taken as written
  EXPECT_EQ(name_from_file(tree, "cfg/c.yaml", "trajectory: {name: circle}\n"), "circle");
  EXPECT_EQ(name_from_file(tree, "cfg/d.yaml", "trajectory: {name: lemniscate}\n"), "lemniscate");
  EXPECT_EQ(name_from_file(tree, "cfg/e.yaml", "trajectory: {name: multi-lemniscate}\n"),
            "multi-lemniscate");
}

TEST(ConfigFile, FileWithoutTrajectoryNameKeepsAnEarlierName) {
  TempTree tree("keepname");
  AppConfig c;
  std::string error;
  c.trajectory.name = "rel/earlier.csv";  // e.g. from the command line: relative to the CWD
  const fs::path none = tree.write("b/none.yaml", "ocp: {horizon: 25}\n");
  ASSERT_TRUE(apply_config_file(none.string(), &c, &error)) << error;
  EXPECT_EQ(c.trajectory.name, "rel/earlier.csv");
  const fs::path other = tree.write("b/other.yaml", "trajectory: {multi_laps: 4}\n");
  ASSERT_TRUE(apply_config_file(other.string(), &c, &error)) << error;
  EXPECT_EQ(c.trajectory.name, "rel/earlier.csv");
  EXPECT_EQ(c.trajectory.multi_laps, 4);
  const fs::path empty = tree.write("b/empty.yaml", "# nothing\n");
  ASSERT_TRUE(apply_config_file(empty.string(), &c, &error)) << error;
  EXPECT_EQ(c.trajectory.name, "rel/earlier.csv");

  // A name resolved by one file stays as it is under a later file from another folder.
  const fs::path first = tree.write("a/first.yaml", "trajectory: {name: x.csv}\n");
  ASSERT_TRUE(apply_config_file(first.string(), &c, &error)) << error;
  EXPECT_EQ(c.trajectory.name, (tree.root() / "a" / "x.csv").string());
  ASSERT_TRUE(apply_config_file(other.string(), &c, &error)) << error;
  EXPECT_EQ(c.trajectory.name, (tree.root() / "a" / "x.csv").string());
}

TEST(ConfigFile, YamlTextKeepsARelativeName) {
  AppConfig c;
  EXPECT_EQ(apply_error("trajectory: {name: path.csv}\n", &c), "");
  EXPECT_EQ(c.trajectory.name, "path.csv");
  EXPECT_EQ(apply_error("trajectory: {name: sub/../x.csv}\n", &c), "");
  EXPECT_EQ(c.trajectory.name, "sub/../x.csv");
}

TEST(ConfigFile, InvalidFileLeavesTheConfigUnchanged) {
  TempTree tree("badname");
  AppConfig c;
  c.trajectory.name = "circle";
  c.ocp.horizon = 17;
  std::string error;
  const fs::path bad =
      tree.write("d/bad.yaml", "trajectory: {name: path.csv}\nocp: {horizon: 20, horizn: 3}\n");
  EXPECT_FALSE(apply_config_file(bad.string(), &c, &error));
  EXPECT_EQ(error, bad.string() + ": unknown key 'ocp.horizn' (did you mean 'ocp.horizon'?)");
  EXPECT_EQ(c.trajectory.name, "circle");
  EXPECT_EQ(c.ocp.horizon, 17);
  const fs::path invalid = tree.write("d/invalid.yaml", "trajectory: {name: path.csv}\n"
                                                        "ocp: {horizon: 0}\n");
  EXPECT_FALSE(apply_config_file(invalid.string(), &c, &error));
  EXPECT_TRUE(contains(error, "ocp.horizon")) << error;
  EXPECT_EQ(c.trajectory.name, "circle");
  EXPECT_EQ(c.ocp.horizon, 17);
}

// The daemon's case: /etc/skid-nmpc/skid-nmpcd.yaml naming a CSV next to it, run from another
// working directory (here: the test's own, which has no such file).
TEST(ConfigFile, TrajectoryFileNextToTheConfigLoads) {
  TempTree tree("e2e");
  const std::string csv_name = "next_to_config_" + std::to_string(::getpid()) + ".csv";
  ASSERT_FALSE(fs::exists(csv_name)) << "the working directory must not have " << csv_name;
  tree.write("etc/skid-nmpc/" + csv_name, "t,x,y\n0,0,0\n1,0.25,0\n2,0.5,0\n3,0.75,0\n4,1,0\n");
  const fs::path cfg =
      tree.write("etc/skid-nmpc/skid-nmpcd.yaml", "trajectory: {name: " + csv_name + "}\n");
  AppConfig c;
  std::string error;
  ASSERT_TRUE(apply_config_file(cfg.string(), &c, &error)) << error;
  auto tr = make_trajectory(c.trajectory, &error);
  ASSERT_NE(tr, nullptr) << error;
  EXPECT_NEAR(tr->duration_s(), 4.0, 1e-9);

  // The name as written (the old behaviour: from the working directory) does not load.
  TrajectoryConfig unresolved = c.trajectory;
  unresolved.name = csv_name;
  error.clear();
  EXPECT_EQ(make_trajectory(unresolved, &error), nullptr);
  EXPECT_TRUE(contains(error, csv_name)) << error;

  // A relative config path: the name stays relative to the working directory, and still loads.
  const fs::path rel_cfg = fs::relative(cfg, fs::current_path());
  ASSERT_FALSE(rel_cfg.empty());
  ASSERT_TRUE(rel_cfg.is_relative()) << rel_cfg;
  AppConfig r;
  ASSERT_TRUE(apply_config_file(rel_cfg.string(), &r, &error)) << error;
  EXPECT_EQ(r.trajectory.name, (rel_cfg.parent_path() / csv_name).string());
  EXPECT_TRUE(fs::path(r.trajectory.name).is_relative()) << r.trajectory.name;
  EXPECT_NE(make_trajectory(r.trajectory, &error), nullptr) << error;
}

// --- plant.vslam_error_file: resolved like trajectory.name, read by validation ----------------

TEST(ConfigFile, VslamErrorFileIsFromTheFilesFolderAndChecked) {
  TempTree tree("vslamerr");
  tree.write("etc/errors/e.csv", "t,dx,dy,dalpha\n0,0,0,0\n0.05,0.001,0,0\n");
  const fs::path cfg = tree.write("etc/sim.yaml", "plant: {vslam_error_file: errors/e.csv}\n");
  AppConfig c;
  std::string error;
  ASSERT_TRUE(apply_config_file(cfg.string(), &c, &error)) << error;
  EXPECT_EQ(c.plant.vslam_error_file, (tree.root() / "etc" / "errors" / "e.csv").string());

  // A missing file, a bad row and a negative scale are configuration errors naming the key.
  const fs::path missing = tree.write("etc/m.yaml", "plant: {vslam_error_file: nope.csv}\n");
  AppConfig d;
  EXPECT_FALSE(apply_config_file(missing.string(), &d, &error));
  EXPECT_TRUE(contains(error, "plant.vslam_error_file: ")) << error;
  EXPECT_TRUE(contains(error, "nope.csv")) << error;
  tree.write("etc/bad.csv", "t,dx,dy,dalpha\n0,0,0,0\n0.05,x,0,0\n");
  const fs::path bad = tree.write("etc/b.yaml", "plant: {vslam_error_file: bad.csv}\n");
  EXPECT_FALSE(apply_config_file(bad.string(), &d, &error));
  EXPECT_TRUE(contains(error, "plant.vslam_error_file: ")) << error;
  EXPECT_TRUE(contains(error, "bad.csv: line 3: column 2")) << error;
  EXPECT_TRUE(contains(apply_error("plant: {vslam_error_scale: -1}\n"), "plant.vslam_error_scale"));
  // The shipped series loads through the shipped simulator config's folder.
  const std::string shipped = "plant: {vslam_error_file: " + kSource +
                              "/config/vslam-errors/fr2_desk_orb.csv, vslam_error_scale: 3}\n";
  EXPECT_EQ(apply_error(shipped), "");
}


}  // namespace
}  // namespace skid
