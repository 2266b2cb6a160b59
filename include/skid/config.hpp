// YAML -> typed, validated settings. Every error names the key (e.g. "ocp.u_max[1]: must be
// > ocp.u_min[1] (0.1), got 0.05") so a bad file is fixed in one go.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "skid/controller.hpp"
#include "skid/estimator.hpp"
#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/plant.hpp"
#include "skid/protocol.hpp"
#include "skid/solver.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// What the closed loop in simulated time (skid-eval, closed-loop tests) needs besides the parts.
struct SimParams {
  double control_rate_hz = 1000.0;   // controller cycle; the plant runs at plant.loop_rate_hz
  double duration_s = 0.0;           // 0: the trajectory's own duration
  Pose initial_offset = Pose::Zero();  // start pose relative to the reference start
  bool IsValid(std::string* error) const;
};

struct TrajectoryConfig {
  std::string name = "lemniscate";   // circle | lemniscate | multi-lemniscate | file path
                                     // (relative: see apply_config_file)
  CircleParams circle;
  LemniscateParams lemniscate;
  int multi_laps = 3;                // laps of "multi-lemniscate"
};

// Real-time settings of a process's periodic thread (daemon.realtime, simulator.realtime). Each
// one is best effort: a failure is reported and the process continues without it.
struct RealtimeParams {
  int fifo_priority = 0;     // SCHED_FIFO priority 1..99; 0 = normal scheduling
  int cpu_affinity = -1;     // pin the loop thread to this CPU; -1 = no pinning
  bool lock_memory = false;  // mlockall(MCL_CURRENT | MCL_FUTURE)
};

// Status and logging (daemon.status / simulator.status); runs off the real-time thread.
struct StatusParams {
  double interval_s = 1.0;        // status line / sd_notify STATUS every this often
  std::string log_level = "info"; // trace | debug | info | warn | error | off
  std::string log_file;           // empty: stderr (journald under systemd)
  double warn_throttle_s = 1.0;   // at most one warning of a kind (overrun, reject, ...) per this
};

// skid-nmpcd (issue 3): sockets, rates, timeouts and the safety behaviour. Times are compared
// with the receive time of the newest accepted packet of each stream (daemon's monotonic clock).
struct DaemonParams {
  std::string bind_address = "127.0.0.1";   // local IPv4 address for the two input sockets
  int pose_port = 47601;                    // receives POSE (VSLAM)
  int wheel_port = 47602;                   // receives WHEEL_SPEEDS (low-level controller)
  std::string command_address = "127.0.0.1";  // WHEEL_COMMAND destination (low-level controller)
  int command_port = 47603;
  // Source IPv4 addresses accepted on the input sockets; empty list = any sender. Others are
  // dropped and counted as protocol::RejectReason::kForeignSender.
  std::vector<std::string> allowed_senders = {"127.0.0.1"};
  double control_rate_hz = 1000.0;    // periodic loop (absolute deadlines); one command per cycle
  double pose_timeout_s = 0.25;       // newest pose older than this: continue on odometry
  double odometry_limit_s = 1.0;      // how long after pose_timeout_s to continue on odometry;
                                      // then decelerate within ocp.du bounds to STOP
  double wheel_timeout_s = 0.02;      // newest wheel speeds older than this: STOP
  int max_consecutive_fallbacks = 50; // K failed / non-finite solves in a row: decelerate to STOP
  double recovery_hold_s = 0.5;       // after a fault, both streams fresh this long: re-initialise,
                                      // then RUN
  double decel_rad_s2 = 0.2;          // wheel-speed ramp to zero when stopping; at most the
                                      // smallest ocp.du bound magnitude
  double sequence_restart_timeout_s = 0.5;  // SequenceFilter::Params::restart_timeout_ns
  double min_pose_quality = 0.0;      // POSE with a lower quality is ignored (counted)
  protocol::Limits limits;            // plausibility limits for decoding
  RealtimeParams realtime;
  StatusParams status;
  int histogram_max_us = 100000;      // cycle-time histogram range (1 us bins)
};

// skid-sim (issue 3, tools/): the low-level controller and the platform as a process. Its ports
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
};

struct SkidConfig {
  PlatformParams platform;
  OcpParams ocp;
  SolverParams solver;
  EstimatorParams estimator;
  PlantParams plant;
  SimParams sim;
  TrajectoryConfig trajectory;
  DaemonParams daemon;        // YAML section "daemon"
  SimProcessParams simulator; // YAML section "simulator"
};

// Checks of the process sections (ports in [1, 65535], distinct input ports, dotted-quad IPv4
// addresses, positive rates and timeouts, ...). `prefix` names the section in errors ("daemon").
bool validate(const DaemonParams& d, std::string* error, const std::string& prefix = "daemon");
bool validate(const SimProcessParams& s, std::string* error,
              const std::string& prefix = "simulator");
// True when `text` is a dotted-quad IPv4 address ("127.0.0.1").
bool is_ipv4_address(const std::string& text);

// Overlay the YAML text / file on *config (keys absent keep their values). Unknown keys are
// errors. Validates the whole result. Returns false and sets *error on the first problem, leaving
// *config unchanged (all or nothing). An empty document changes nothing.
// YAML shape: one mapping per struct, keys = field names (`ocp: {horizon: 30, q_pose: [20, 20,
// 12]}`); vectors as lists; enums as text (integrator euler|rk4, effort absolute|deviation,
// solver.backend ipopt|rti, solver.ipopt.hessian limited-memory|exact|gauss-newton); solver.ipopt.options
// a mapping of option name to scalar (merged by name). config/skid-nmpcd.yaml and
// config/skid-sim.yaml document every key.
// apply_config_yaml keeps a relative trajectory.name file path as given (relative to the working
// directory, like paths on the command line).
bool apply_config_yaml(const std::string& yaml_text, SkidConfig* config, std::string* error);
// As apply_config_yaml, except: when the file itself sets trajectory.name to a relative path (not
// circle | lemniscate | multi-lemniscate), it is stored joined to the file's folder, not
// normalised (".." keeps its file-system meaning through symlinks):
// (`/etc/skid-nmpc/skid-nmpcd.yaml` with `name: lemniscate.csv` gives
// `/etc/skid-nmpc/lemniscate.csv`; a relative config path stays relative to the working
// directory: `config/skid-nmpcd.yaml` with `name: trajectories/bump.csv` gives
// `config/trajectories/bump.csv`). Absolute paths, built-in names and a name set by an earlier
// overlay are left as they are. Errors start with the path.
bool apply_config_file(const std::string& path, SkidConfig* config, std::string* error);
// Every section's checks (the Params' IsValid) plus cross-checks between sections, e.g.
// estimator.history_s > plant.vslam_latency_s.
bool validate(const SkidConfig& config, std::string* error);

// The trajectory the config names (nullptr and *error on failure).
std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& t, std::string* error);

}  // namespace skid
