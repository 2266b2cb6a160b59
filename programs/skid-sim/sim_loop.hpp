// skid-sim's real-time loop (docs/daemon.md): at plant.loop_rate_hz with absolute deadlines it
// takes the newest valid WHEEL_COMMAND, steps the plant once per elapsed deadline (braking
// without a RUN command for simulator.command_timeout_s), sends WHEEL_SPEEDS at
// simulator.wheel_rate_hz and POSE as the plant's VSLAM delivers fixes, and scores tracking
// while RUN commands arrive: against the reference at the trajectory time each WHEEL_COMMAND
// carries (the one the daemon was tracking), and, for comparison, against the simulator's clock
// since the first RUN command; their difference is the schedule lag.
#pragma once
#include <boost/asio/ip/udp.hpp>
#include <cstdint>
#include <cstdio>

#include "runtime/rt.hpp"
#include "app_config/app_config.hpp"
#include "skid/config.hpp"
#include "skid/metrics.hpp"
#include "skid/plant.hpp"
#include "skid/protocol.hpp"
#include "skid/trajectory.hpp"
#include "runtime/udp.hpp"

namespace skid {

struct SimOptions {
  double duration_s = 0.0;  // 0: until a stop signal
  double pose_gap_at_s = -1.0, pose_gap_s = 0.0;  // test: no POSE in [at, at + gap) (VSLAM outage)
  std::FILE* log_csv = nullptr;  // CSV rows while tracking (header written by the caller)
  double log_rate_hz = 100.0;
  // One row per accepted WHEEL_COMMAND, as received (header: kCommandsCsvHeader): the stream the
  // platform got, for checks of its bounds and rate (tests/e2e).
  std::FILE* commands_csv = nullptr;
};

// The columns of SimOptions::commands_csv: receive time (kernel) and the time the loop read it
// (CLOCK_MONOTONIC ns: a late read is a stall of this loop), the command's header and payload
// (setpoints and trajectory time bit-exact), the side speeds of the WHEEL_SPEEDS it names (what
// the daemon measured; empty if no longer known), and the plant's true pose with the reference
// at the command's trajectory time when it was read.
inline constexpr const char* kCommandsCsvHeader =
    "rx_ns,read_ns,sender_ns,sequence,mode,right,left,trajectory_time_s,pose_sequence,wheel_sequence,"
    "measured_right,measured_left,plant_time_s,true_x,true_y,true_alpha,ref_x,ref_y,ref_alpha";

struct SimStats {
  // Against the reference at the commanded trajectory time (WHEEL_COMMAND.trajectory_time_s,
  // advanced by the plant time since the command arrived).
  ErrorStats pos_err, pos_err_meas, head_err, vel_err;
  ErrorStats pos_err_clock;  // against the simulator's clock: first RUN + elapsed plant time
  // Schedule lag: simulator clock minus commanded trajectory time, beyond the offset at the first
  // RUN command (so 0 while the daemon keeps the schedule; grows while its clock pauses).
  double max_schedule_lag_s = 0.0, final_schedule_lag_s = 0.0;
  double first_run_trajectory_s = 0.0;  // trajectory time of the first RUN command
  LatencyHistogram cycle_hist{100000};
  long cycles = 0, braking_cycles = 0, command_timeouts = 0, commands_out_of_bounds = 0;
  double max_cmd_gap_s = 0.0, max_run_gap_s = 0.0;
  double first_run_plant_s = -1.0;  // trajectory time 0 (plant clock)
  long tracked_steps = 0;
  long poses_withheld = 0;
  long max_wheel_seq_lag = 0;
  long commands_lagging_100 = 0;  // RUN commands > 100 wheel samples behind
  long steps = 0, pose_sent = 0, wheel_sent = 0, send_errors = 0;
  protocol::RejectCounters cmd_counts;  // foreign senders added by SimLoop::run at the end
  long mode_count[4] = {0, 0, 0, 0};    // by protocol::CommandMode
  bool have_cmd = false;
  protocol::CommandMode last_cmd_mode = protocol::CommandMode::kStop;
};

struct SimSockets {
  UdpEndpoint* sock = nullptr;  // bound to simulator.command_port; also sends
  boost::asio::ip::udp::endpoint pose, wheel;
  // simulator.auth: signs POSE / WHEEL_SPEEDS, accepts only signed commands; off when size 0.
  protocol::AuthKey key;
  const protocol::AuthKey* auth_key() const { return key.enabled() ? &key : nullptr; }
};

class SimLoop {
 public:
  SimLoop(const AppConfig& config, const Trajectory& traj, Plant* plant, const SimSockets& io,
          const SimOptions& opt);
  void run();  // until stop_signal() or opt.duration_s
  const SimStats& stats() const { return s_; }
  const rt::PeriodicTimer& timer() const { return timer_; }
  double dt_s() const { return dt_s_; }  // one plant step

 private:
  void receive_commands();
  void step();  // one plant step with its sends and scoring
  void send_poses(double t, bool run);
  void log_command(const protocol::WheelCommandMessage& m, int64_t rx_ns, int64_t read_ns);
  void score(double t);
  // The reference time the daemon is tracking at plant time t (its newest command's trajectory
  // time plus the plant time since it arrived) and the simulator-clock one.
  double commanded_trajectory_s(double t) const {
    return last_cmd_.trajectory_time_s + (t - last_cmd_s_);
  }
  double clock_trajectory_s(double t) const {
    return s_.first_run_trajectory_s + (t - s_.first_run_plant_s);
  }
  uint64_t plant_to_ns(double t_s) const {
    return static_cast<uint64_t>(t0_ns_ + static_cast<int64_t>(t_s * 1e9));
  }

  const AppConfig& config_;
  const SimProcessParams& sp_;
  const Trajectory& traj_;
  Plant* plant_;
  SimSockets io_;
  SimOptions opt_;
  const double dt_s_;
  const int64_t period_ns_;
  const int wheel_every_, log_every_;
  rt::PeriodicTimer timer_;
  int64_t t0_ns_ = 0;
  protocol::SequenceFilter cmd_filter_;
  SimStats s_;
  protocol::WheelCommandMessage last_cmd_;
  double last_cmd_s_ = -1e300;  // plant clock of the newest valid command
  bool braking_ = true;
  WheelSpeeds setpoint_ = WheelSpeeds::Zero();
  Pose last_fix_ = Pose::Zero();
  bool have_fix_ = false;
  uint32_t pose_seq_ = 0, wheel_seq_ = 0;
  // Side speeds of the last kSentWheels WHEEL_SPEEDS sent, by sequence % kSentWheels: the
  // measurement a command was computed from (its wheel_sequence), for commands_csv.
  static constexpr uint32_t kSentWheels = 4096;
  double sent_side_[kSentWheels][2] = {};
  uint8_t out_[protocol::kMaxMessageSize] = {};
};

}  // namespace skid
