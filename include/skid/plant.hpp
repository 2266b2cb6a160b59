// The simulated platform (not the controller's model): per side a hydraulic drive with lag,
// dead zone and saturation under a robust wheel-velocity loop at 1 kHz (the Beckhoff loop);
// skid-steer kinematics with slip; noisy wheel-speed sensors; VSLAM with noise, latency, dropouts.
#pragma once
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "skid/plant_vslam_error.hpp"
#include "skid/types.hpp"

namespace skid {

struct PlantParams {
  // True geometry (may differ from the controller's PlatformParams on purpose).
  double wheel_radius_m = 0.5;
  double half_track_m = 0.95;
  // Hydraulic drive per side: first-order lag from valve command to wheel speed.
  double drive_time_constant_s = 0.15;
  double drive_dead_zone_rad_s = 0.05;   // valve command magnitude that gives no motion
  double drive_max_speed_rad_s = 1.2;
  double drive_max_accel_rad_s2 = 2.0;
  // Low-level wheel-velocity controller (PI with anti-windup + dead-zone compensation).
  double loop_rate_hz = 1000.0;
  double vel_kp = 2.0;
  double vel_ki = 8.0;
  double vel_feedforward = 1.0;            // valve = kff * setpoint + PI + compensation
  double vel_integral_limit_rad_s = 0.1;   // anti-windup clamp on |ki * integral|
  double dead_zone_compensation_rad_s = 0.04;  // added along the setpoint's sign
  // Slip: ICR expansion factor (>= 1: actual yaw rate = kinematic / chi), lateral slip gain
  // (side velocity = gain * vx * wz), and longitudinal slip (fraction of wheel speed lost).
  double icr_expansion = 1.1;
  double lateral_slip_gain = 0.05;
  double longitudinal_slip = 0.01;
  // Sensors.
  double wheel_speed_noise_rad_s = 0.005;  // std per wheel sample
  double vslam_rate_hz = 20.0;
  double vslam_position_noise_m = 0.01;    // std
  double vslam_heading_noise_rad = 0.003;  // std
  double vslam_latency_s = 0.06;           // capture to delivery
  double vslam_dropout_probability = 0.02; // per fix
  // A recorded VSLAM error series (docs/vslam-error.md) added to each fix in the true pose's
  // frame, times vslam_error_scale, before the white noise above; "" for none. The Plant reads
  // the file at construction (read_vslam_error_file).
  std::string vslam_error_file;
  double vslam_error_scale = 1.0;
  uint64_t seed = 1;

  bool IsValid(std::string* error) const;
  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  template <typename F>
  void for_each_field(F&& f) {
    f("wheel_radius_m", &wheel_radius_m);
    f("half_track_m", &half_track_m);
    f("drive_time_constant_s", &drive_time_constant_s);
    f("drive_dead_zone_rad_s", &drive_dead_zone_rad_s);
    f("drive_max_speed_rad_s", &drive_max_speed_rad_s);
    f("drive_max_accel_rad_s2", &drive_max_accel_rad_s2);
    f("loop_rate_hz", &loop_rate_hz);
    f("vel_kp", &vel_kp);
    f("vel_ki", &vel_ki);
    f("vel_feedforward", &vel_feedforward);
    f("vel_integral_limit_rad_s", &vel_integral_limit_rad_s);
    f("dead_zone_compensation_rad_s", &dead_zone_compensation_rad_s);
    f("icr_expansion", &icr_expansion);
    f("lateral_slip_gain", &lateral_slip_gain);
    f("longitudinal_slip", &longitudinal_slip);
    f("wheel_speed_noise_rad_s", &wheel_speed_noise_rad_s);
    f("vslam_rate_hz", &vslam_rate_hz);
    f("vslam_position_noise_m", &vslam_position_noise_m);
    f("vslam_heading_noise_rad", &vslam_heading_noise_rad);
    f("vslam_latency_s", &vslam_latency_s);
    f("vslam_dropout_probability", &vslam_dropout_probability);
    f("vslam_error_file", &vslam_error_file);
    f("vslam_error_scale", &vslam_error_scale);
    f("seed", &seed);
  }
};

// The random-plant distribution (docs/plants.md): plant `index` of the suite drawn with `seed`,
// every other field as in `nominal`. Each parameter is uniform in its documented range (wheel
// radius and half track +-5 % of nominal, ICR expansion 1.0-1.8, lateral slip gain 0-0.2,
// longitudinal slip 0-0.05, drive lag 0.05-0.4 s, dead zone 0-0.1 rad/s, VSLAM position noise
// 0.5-3 cm, latency 20-150 ms, dropouts 0-15 %); the plant's own noise seed is drawn too.
// Deterministic across machines and compilers: a SplitMix64 stream per (seed, index) and explicit
// transforms, no std:: distribution (their output is implementation-defined).
PlantParams random_plant(const PlantParams& nominal, uint64_t seed, int index);

// pose.alpha is wrapped to (-pi, pi] like a real VSLAM's: unwrap it near a known heading.
struct VslamFix {
  double capture_time_s = 0.0;
  double delivery_time_s = 0.0;
  Pose pose = Pose::Zero();
};

class Plant {
 public:
  // Precondition: params.IsValid(); invalid params throw std::invalid_argument with IsValid's
  // message.
  Plant(const PlantParams& params, const Pose& initial_pose);

  // Wheel speed setpoints [right, left] rad/s for the low-level loop (held until changed).
  void set_command(const WheelSpeeds& cmd);
  // Advance the true state by one low-level cycle (1 / loop_rate_hz) to time t + dt.
  void step();
  double time_s() const { return t_; }

  const Pose& true_pose() const { return pose_; }
  // True world-frame pose rate [m/s, m/s, rad/s].
  const Vec3& true_rate() const { return rate_; }
  // True side wheel speeds [right, left].
  WheelSpeeds true_wheel_speeds() const { return wheel_; }

  // Noisy wheel speed measurement, wheels FL, FR, RR, RL [rad/s].
  std::array<double, 4> measure_wheel_speeds();
  // A VSLAM fix whose delivery time has come (at most one per call); false when none is due.
  bool poll_vslam(VslamFix* fix);

 private:
  PlantParams p_;
  std::mt19937_64 rng_;        // wheel-speed noise
  std::mt19937_64 vslam_rng_;  // VSLAM noise and dropouts (independent of how often wheels are read)
  long steps_ = 0;             // t_ = steps_ / loop_rate_hz (no drift)
  long vslam_captures_ = 0;    // next capture at vslam_captures_ / vslam_rate_hz
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::normal_distribution<double> vslam_normal_{0.0, 1.0};  // own cache: streams stay apart
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  double t_ = 0.0;
  Pose pose_;
  Vec3 rate_ = Vec3::Zero();
  WheelSpeeds cmd_ = WheelSpeeds::Zero();
  WheelSpeeds wheel_ = WheelSpeeds::Zero();
  WheelSpeeds valve_ = WheelSpeeds::Zero();
  WheelSpeeds integ_ = WheelSpeeds::Zero();
  // Fixes captured but not yet delivered (latency), small fixed ring.
  std::array<VslamFix, 64> pending_{};
  VslamErrorSeries vslam_error_;  // empty without plant.vslam_error_file
  int pending_head_ = 0, pending_count_ = 0;
  void capture_vslam();
};

}  // namespace skid
