// The applications' settings (skid-nmpcd, skid-sim, skid-replay, skid-eval, skid-bench): the
// core's SkidConfig plus the process sections "daemon" and "simulator" (sockets, rates, real-time
// thread, status). Kept out of the core's public headers: the core has no sockets or processes.
// config/skid-nmpcd.yaml and config/skid-sim.yaml document every key.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "skid/config.hpp"
#include "skid/enum_names.hpp"
#include "skid/protocol.hpp"

namespace skid {

// Real-time settings of a process's periodic thread (daemon.realtime, simulator.realtime). Each
// one is best effort: a failure is reported and the process continues without it.
struct RealtimeParams {
  int fifo_priority = 0;     // SCHED_FIFO priority 1..99; 0 = normal scheduling
  int cpu_affinity = -1;     // pin the loop thread to this CPU; -1 = no pinning
  bool lock_memory = false;  // mlockall(MCL_CURRENT | MCL_FUTURE)
  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  template <typename F>
  void for_each_field(F&& f) {
    f("fifo_priority", &fifo_priority);
    f("cpu_affinity", &cpu_affinity);
    f("lock_memory", &lock_memory);
  }
};

// Status and logging (daemon.status / simulator.status); runs off the real-time thread.
struct StatusParams {
  double interval_s = 1.0;        // status line / sd_notify STATUS every this often
  std::string log_level = "info"; // trace | debug | info | warn | error | off
  std::string log_file;           // empty: stderr (journald under systemd)
  double warn_throttle_s = 1.0;   // at most one warning of a kind (overrun, reject, ...) per this
  template <typename F>
  void for_each_field(F&& f) {
    f("interval_s", &interval_s);
    f("log_level", &log_level);
    f("log_file", &log_file);
    f("warn_throttle_s", &warn_throttle_s);
  }
};

// Optional datagram authentication (daemon.auth / simulator.auth; docs/protocol.md,
// "Authentication"): with a key file every datagram sent is signed and only signed datagrams
// with the right tag are accepted (bad_auth otherwise). The file's checks:
// src/app_config/auth_key.hpp.
struct AuthParams {
  std::string key_file;  // absolute path; empty = authentication off
  template <typename F>
  void for_each_field(F&& f) {
    f("key_file", &key_file);
  }
};

// --- start gate (daemon.start; docs/safety.md, "Start gate") -----------------------------------
// Where RUN joins the trajectory: at the trajectory time it starts from (0 on a first start, the
// paused time after a recovery), or at the reference time nearest to the measured position,
// searched along the whole trajectory on a first start and forward from the current time after
// a recovery (the trajectory time never goes back).
enum class StartJoin { kBeginning, kNearest };
template <>
struct EnumNames<StartJoin> {
  static constexpr EnumName<StartJoin> kTable[] = {{StartJoin::kBeginning, "beginning"},
                                                   {StartJoin::kNearest, "nearest"}};
};
struct StartParams {
  double max_position_error_m = 0.5;    // RUN only this close to the reference it joins
  double max_heading_error_rad = 0.35;  // ... and this heading error (20 deg; forward_only only)
  StartJoin join = StartJoin::kBeginning;
  template <typename F>
  void for_each_field(F&& f) {
    f("max_position_error_m", &max_position_error_m);
    f("max_heading_error_rad", &max_heading_error_rad);
    f("join", &join);
  }
};

// --- recovery (daemon.recovery; docs/safety.md, "Recovery and the trajectory clock") ------------
// What the trajectory clock does while the daemon is not in RUN after it once was (DECEL, STOP,
// the recovery hold): pause (the reference waits where the platform stopped; the run ends late by
// the time lost) or catch_up (the reference keeps its schedule; after recovery, which passes the
// start gate against the reference at the moved time, the controller catches up within its speed
// and rate bounds).
enum class RecoveryClock { kPause, kCatchUp };
template <>
struct EnumNames<RecoveryClock> {
  static constexpr EnumName<RecoveryClock> kTable[] = {{RecoveryClock::kPause, "pause"},
                                                       {RecoveryClock::kCatchUp, "catch_up"}};
};
struct RecoveryParams {
  RecoveryClock clock = RecoveryClock::kPause;
  template <typename F>
  void for_each_field(F&& f) {
    f("clock", &clock);
  }
};

// The daemon core's safety behaviour (src/daemon_core/core.hpp). Ages are measured from the receive
// time of the newest accepted packet of each stream (daemon's monotonic clock). In YAML these
// keys sit directly in the "daemon" section.
struct SafetyParams {
  double control_rate_hz = 1000.0;    // periodic loop (absolute deadlines); one command per cycle
  double pose_timeout_s = 0.25;       // newest pose older than this: continue on odometry
  double odometry_limit_s = 1.0;      // how long after pose_timeout_s to continue on odometry;
                                      // then decelerate within ocp.du bounds to STOP
  double wheel_timeout_s = 0.1;       // newest wheel speeds older than this: STOP (docs/safety.md)
  int max_consecutive_failures = 50;  // K failed / non-finite solves in a row: decelerate to STOP
  double recovery_hold_s = 0.5;       // after a fault, both streams fresh this long: re-initialise,
                                      // then RUN
  double decel_rad_s2 = 0.2;          // wheel-speed ramp to zero when stopping; at most the
                                      // smallest ocp.du bound magnitude
  // Graded reaction to late wheel speeds (docs/safety.md): up to this age RUN continues on the
  // plan's predicted speeds (the low-level loop keeps controlling the wheels), then DECEL until
  // wheel_timeout_s, then STOP. wheel_predict_s >= wheel_timeout_s: no DECEL window (STOP at
  // wheel_timeout_s, as before the graded reaction).
  double wheel_predict_s = 0.05;
  // Off-path guard (docs/safety.md, "Off-path guard"): in RUN, the estimate farther than this
  // from the reference being tracked, or its heading farther off (not while a bidirectional
  // start turns in place), for path_error_persist_s in a row: DECEL and STOP with reason
  // off_path, latched until the process restarts.
  double max_path_error_m = 0.5;
  double max_path_heading_error_rad = 0.6;
  double path_error_persist_s = 0.2;  // one outlier fix (50 ms apart at 20 Hz) never trips it
  StartParams start;                  // YAML subsection daemon.start
  RecoveryParams recovery;            // YAML subsection daemon.recovery
  // Keys without a section prefix ("wheel_timeout_s: must be ...").
  bool IsValid(std::string* error) const;
  // The YAML keys (in the section "daemon", among DaemonParams' own).
  template <typename F>
  void for_each_field(F&& f) {
    f("control_rate_hz", &control_rate_hz);
    f("pose_timeout_s", &pose_timeout_s);
    f("odometry_limit_s", &odometry_limit_s);
    f("wheel_timeout_s", &wheel_timeout_s);
    f("max_consecutive_failures", &max_consecutive_failures);
    f("recovery_hold_s", &recovery_hold_s);
    f("decel_rad_s2", &decel_rad_s2);
    f("wheel_predict_s", &wheel_predict_s);
    f("max_path_error_m", &max_path_error_m);
    f("max_path_heading_error_rad", &max_path_heading_error_rad);
    f("path_error_persist_s", &path_error_persist_s);
    f("start", &start);
    f("recovery", &recovery);
  }
};

// --- allow-list (daemon.allowed_senders, simulator.allowed_senders; docs/safety.md) ---------
// One entry: an IP address with an optional UDP source port. "10.0.0.5" (any port),
// "10.0.0.5:5000", "::1", "[::1]:5000". Numeric only (no DNS). With a port, another process on the
// same host (another source port) is a foreign sender.
struct AllowedSender {
  bool v6 = false;
  std::array<uint8_t, 16> address{};  // network byte order; IPv4 in the first 4 bytes
  uint16_t port = 0;                  // 0: any source port
};
// False when `text` is not one of the forms above (port 1..65535, decimal, no sign).
bool parse_allowed_sender(const std::string& text, AllowedSender* out);
// The sender (address in network byte order: 4 bytes for IPv4, 16 for IPv6) is on the list, or
// the list is empty (any sender).
bool sender_allowed(const std::vector<AllowedSender>& list, bool v6, const uint8_t* address,
                    uint16_t port);
constexpr const char* kAllowedSenderRule =
    "an IP address with an optional port (10.0.0.5, 10.0.0.5:5000, [::1]:5000)";

// skid-nmpcd: sockets and the safety behaviour (its SafetyParams part, one definition).
struct DaemonParams : SafetyParams {
  std::string bind_address = "127.0.0.1";   // local IPv4 address for the two input sockets
  int pose_port = 47601;                    // receives POSE (VSLAM)
  int wheel_port = 47602;                   // receives WHEEL_SPEEDS (low-level controller)
  std::string command_address = "127.0.0.1";  // WHEEL_COMMAND destination (low-level controller)
  int command_port = 47603;
  // Senders accepted on the input sockets (AllowedSender: address, optionally with the source
  // port); empty list = any sender. Others are dropped and counted as
  // protocol::RejectReason::kForeignSender.
  std::vector<std::string> allowed_senders = {"127.0.0.1"};
  double sequence_restart_timeout_s = 0.5;  // SequenceFilter::Params::restart_timeout_ns
  double min_pose_quality = 0.0;      // POSE with a lower quality is ignored (counted)
  protocol::Limits limits;            // plausibility limits for decoding
  // SCHED_FIFO 80 and mlockall asked for: the daemon's loop must not wait behind ordinary work
  // (docs/daemon.md); each degrades to a warning where not permitted.
  RealtimeParams realtime{80, -1, true};
  StatusParams status;
  int histogram_max_us = 100000;      // cycle-time histogram range (1 us bins)
  // I/O health (docs/daemon.md, "Sockets and clocks" and "Health").
  int max_send_failures = 20;         // K failed command sends in a row: send fault (STOP attempted,
                                      // watchdog pings stop)
  int receive_buffer_bytes = 0;       // SO_RCVBUF of each input socket; 0 = the kernel's default
  AuthParams auth;                    // YAML subsection daemon.auth
  // The YAML keys of the section "daemon", SafetyParams' among them.
  template <typename F>
  void for_each_field(F&& f) {
    f("bind_address", &bind_address);
    f("pose_port", &pose_port);
    f("wheel_port", &wheel_port);
    f("command_address", &command_address);
    f("command_port", &command_port);
    f("allowed_senders", &allowed_senders);
    SafetyParams::for_each_field(f);
    f("sequence_restart_timeout_s", &sequence_restart_timeout_s);
    f("min_pose_quality", &min_pose_quality);
    f("limits", &limits);
    f("realtime", &realtime);
    f("status", &status);
    f("histogram_max_us", &histogram_max_us);
    f("max_send_failures", &max_send_failures);
    f("receive_buffer_bytes", &receive_buffer_bytes);
    f("auth", &auth);
  }
};

// skid-sim (tools/): the low-level controller and the platform as a process. Its ports
// mirror the daemon's: it receives on daemon.command_port and sends to daemon.pose_port /
// daemon.wheel_port. The plant itself is SkidConfig::plant; the start pose is the trajectory's
// start plus sim.initial_offset.
struct SimProcessParams {
  std::string bind_address = "127.0.0.1";  // local IPv4 address for the command socket
  int command_port = 47603;                // receives WHEEL_COMMAND
  std::string pose_address = "127.0.0.1";  // POSE destination (the daemon)
  int pose_port = 47601;
  std::string wheel_address = "127.0.0.1"; // WHEEL_SPEEDS destination (the daemon)
  int wheel_port = 47602;
  std::vector<std::string> allowed_senders = {"127.0.0.1"};  // empty list = any sender
  double wheel_rate_hz = 1000.0;   // WHEEL_SPEEDS send rate (POSE at plant.vslam_rate_hz)
  double command_timeout_s = 0.05; // no valid command for this long: brake, as the Beckhoff does
  double brake_decel_rad_s2 = 1.0; // wheel-speed setpoint ramp to zero when braking / on STOP
  double duration_s = 0.0;         // 0: run until SIGTERM / SIGINT (--duration-s overrides)
  double sequence_restart_timeout_s = 0.5;
  protocol::Limits limits;
  RealtimeParams realtime;
  StatusParams status;
  AuthParams auth;                 // YAML subsection simulator.auth (signs what it sends)
  // The YAML keys of the section "simulator".
  template <typename F>
  void for_each_field(F&& f) {
    f("bind_address", &bind_address);
    f("command_port", &command_port);
    f("pose_address", &pose_address);
    f("pose_port", &pose_port);
    f("wheel_address", &wheel_address);
    f("wheel_port", &wheel_port);
    f("allowed_senders", &allowed_senders);
    f("wheel_rate_hz", &wheel_rate_hz);
    f("command_timeout_s", &command_timeout_s);
    f("brake_decel_rad_s2", &brake_decel_rad_s2);
    f("duration_s", &duration_s);
    f("sequence_restart_timeout_s", &sequence_restart_timeout_s);
    f("limits", &limits);
    f("auth", &auth);
    f("realtime", &realtime);
    f("status", &status);
  }
};

// --- operator interface (section "operator"; docs/operator.md) --------------------------------
// What the daemon does when the commanding client's lease lapses during a mission.
enum class LeaseLost { kPause, kStop, kContinue };
template <>
struct EnumNames<LeaseLost> {
  static constexpr EnumName<LeaseLost> kTable[] = {
      {LeaseLost::kPause, "pause"}, {LeaseLost::kStop, "stop"}, {LeaseLost::kContinue, "continue"}};
};
struct OperatorParams {
  bool enabled = true;                   // false: no gRPC server (the start-up mission only)
  std::string listen = "127.0.0.1:50051";  // HOST:PORT of the gRPC server
  double lease_timeout_s = 2.0;          // a held lease not kept alive this long lapses
  LeaseLost on_lease_lost = LeaseLost::kPause;
  bool require_lease = false;            // true: Start only with a held lease (and its heartbeat)
  int max_points = 100000;               // LoadMission: more points are refused
  // TLS for a remote operator station (all three or none; files checked like daemon.auth's key)
  std::string tls_cert_file, tls_key_file;
  std::string token_file;                // non-empty: every call carries this token (metadata)
  // The YAML keys of the section "operator".
  template <typename F>
  void for_each_field(F&& f) {
    f("enabled", &enabled);
    f("listen", &listen);
    f("lease_timeout_s", &lease_timeout_s);
    f("on_lease_lost", &on_lease_lost);
    f("require_lease", &require_lease);
    f("max_points", &max_points);
    f("tls_cert_file", &tls_cert_file);
    f("tls_key_file", &tls_key_file);
    f("token_file", &token_file);
  }
};

// --- missions (section "mission"; docs/operator.md, "Lifecycle") ------------------------------
struct MissionParams {
  // true: the start-up mission (trajectory.*) starts by itself once the data are fresh (the
  // start gate still applies); false: it waits in HOLD for an operator's Start.
  bool autostart = false;
  template <typename F>
  void for_each_field(F&& f) {
    f("autostart", &autostart);
  }
};

// Everything one application file holds. Derives from SkidConfig so that the core's functions
// (run_closed_loop, make_trajectory of config.trajectory, ...) take it as it is.
struct AppConfig : SkidConfig {
  DaemonParams daemon;         // YAML section "daemon"
  SimProcessParams simulator;  // YAML section "simulator"
  OperatorParams operator_interface;  // YAML section "operator"
  MissionParams mission;       // YAML section "mission"
  // The applications' sections, read in the core's pass (ConfigExtension,
  // src/app_config/app_config.cpp).
  template <typename F>
  void for_each_process_section(F&& f) {
    f("daemon", &daemon);
    f("simulator", &simulator);
    f("operator", &operator_interface);
    f("mission", &mission);
  }
  // Every section of an application's file: the core's, then the applications'.
  template <typename F>
  void for_each_field(F&& f) {
    SkidConfig::for_each_field(f);
    for_each_process_section(f);
  }
};

// Checks of the process sections (ports in [1, 65535], distinct input ports, dotted-quad IPv4
// addresses, positive rates and timeouts, ...). `prefix` names the section in errors ("daemon").
bool validate(const DaemonParams& d, std::string* error, const std::string& prefix = "daemon");
bool validate(const SimProcessParams& s, std::string* error,
              const std::string& prefix = "simulator");
bool validate(const OperatorParams& o, std::string* error, const std::string& prefix = "operator");
// True when `text` is a dotted-quad IPv4 address ("127.0.0.1").
bool is_ipv4_address(const std::string& text);

// As the core's apply_config_yaml / apply_config_file / validate (skid/config.hpp), with the
// process sections and their cross-checks with the core's sections (e.g. daemon.control_rate_hz
// > 1 / ocp.stage_dt_s). All or nothing; unknown keys anywhere are errors.
bool apply_config_yaml(const std::string& yaml_text, AppConfig* config, std::string* error);
bool apply_config_file(const std::string& path, AppConfig* config, std::string* error);
bool validate(const AppConfig& config, std::string* error);
// config_entries (skid/config.hpp) with the process sections: the whole file's keys.
ConfigEntries config_entries(const AppConfig& config);

}  // namespace skid
