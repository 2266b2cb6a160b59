// The simulated platform. Deliberately independent of skid::Model: it is the "real machine".
#include "skid/plant.hpp"
#include "skid/se2.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "skid/check.hpp"

namespace skid {
namespace {

double Sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

// Hydraulic dead zone: no flow below the threshold, then linear (shifted) above it.
double DeadZone(double valve, double dz) {
  const double m = std::abs(valve) - dz;
  return m > 0.0 ? Sign(valve) * m : 0.0;
}

// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit state, one add and a fixed mix per draw, the same
// output on every machine.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : s_(state) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in [lo, hi): the top 53 bits as a double in [0, 1) (exact), then scaled.
  double uniform(double lo, double hi) {
    const double u = static_cast<double>(next() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  }

 private:
  uint64_t s_;
};

}  // namespace

PlantParams random_plant(const PlantParams& nominal, uint64_t seed, int index) {
  // One stream per plant: plant k of a suite does not depend on how many were drawn before it.
  SplitMix64 mix(seed);
  SplitMix64 rng(mix.next() ^ (0xD1B54A32D192ED03ULL * (static_cast<uint64_t>(index) + 1)));
  PlantParams p = nominal;
  // The order of the draws is part of the distribution (docs/plants.md): append, never reorder.
  p.wheel_radius_m = nominal.wheel_radius_m * rng.uniform(0.95, 1.05);
  p.half_track_m = nominal.half_track_m * rng.uniform(0.95, 1.05);
  p.icr_expansion = rng.uniform(1.0, 1.8);
  p.lateral_slip_gain = rng.uniform(0.0, 0.2);
  p.longitudinal_slip = rng.uniform(0.0, 0.05);
  p.drive_time_constant_s = rng.uniform(0.05, 0.4);
  p.drive_dead_zone_rad_s = rng.uniform(0.0, 0.1);
  p.vslam_position_noise_m = rng.uniform(0.005, 0.03);
  p.vslam_latency_s = rng.uniform(0.02, 0.15);
  p.vslam_dropout_probability = rng.uniform(0.0, 0.15);
  p.seed = rng.next();
  return p;
}

bool PlantParams::IsValid(std::string* error) const {
  Check c("plant", error);
  c.positive("wheel_radius_m", wheel_radius_m);
  c.positive("half_track_m", half_track_m);
  c.positive("drive_time_constant_s", drive_time_constant_s);
  c.non_negative("drive_dead_zone_rad_s", drive_dead_zone_rad_s);
  c.positive("drive_max_speed_rad_s", drive_max_speed_rad_s);
  c.positive("drive_max_accel_rad_s2", drive_max_accel_rad_s2);
  c.range("loop_rate_hz", loop_rate_hz, 0.0, 1e6, /*lo_open=*/true);
  c.non_negative("vel_kp", vel_kp);
  c.non_negative("vel_ki", vel_ki);
  c.non_negative("vel_feedforward", vel_feedforward);
  c.non_negative("vel_integral_limit_rad_s", vel_integral_limit_rad_s);
  c.non_negative("dead_zone_compensation_rad_s", dead_zone_compensation_rad_s);
  c.require("icr_expansion", std::isfinite(icr_expansion) && icr_expansion >= 1.0,
            "finite and >= 1", icr_expansion);
  c.finite("lateral_slip_gain", lateral_slip_gain);
  c.range("longitudinal_slip", longitudinal_slip, 0.0, 1.0, false, /*hi_open=*/true);
  c.non_negative("wheel_speed_noise_rad_s", wheel_speed_noise_rad_s);
  c.positive("vslam_rate_hz", vslam_rate_hz);
  c.require("vslam_rate_hz", vslam_rate_hz <= loop_rate_hz,
            "<= plant.loop_rate_hz (" + number_text(loop_rate_hz) + ")", vslam_rate_hz);
  c.non_negative("vslam_position_noise_m", vslam_position_noise_m);
  c.non_negative("vslam_heading_noise_rad", vslam_heading_noise_rad);
  c.non_negative("vslam_latency_s", vslam_latency_s);
  c.range("vslam_dropout_probability", vslam_dropout_probability, 0.0, 1.0);
  // The pending-fix ring holds 64 fixes: the latency may span at most 60 capture periods.
  c.require("vslam_latency_s", vslam_latency_s * vslam_rate_hz <= 60.0,
            "<= 60 / plant.vslam_rate_hz", vslam_latency_s);
  c.non_negative("vslam_error_scale", vslam_error_scale);
  return c.ok();
}

Plant::Plant(const PlantParams& params, const Pose& initial_pose)
    : p_(params), rng_(params.seed), vslam_rng_(params.seed ^ 0x9E3779B97F4A7C15ULL),
      pose_(initial_pose) {
  // A documented precondition, enforced once here at construction (not on the real-time path).
  std::string error;
  if (!p_.IsValid(&error)) throw std::invalid_argument(error);
  if (!initial_pose.allFinite()) throw std::invalid_argument("plant: initial pose not finite");
  if (!p_.vslam_error_file.empty() &&
      !read_vslam_error_file(p_.vslam_error_file, &vslam_error_, &error)) {
    throw std::invalid_argument("plant.vslam_error_file: " + error);
  }
  capture_vslam();  // first fix captured at t = 0
}

void Plant::set_command(const WheelSpeeds& cmd) {
  // A non-finite setpoint is treated as stop (the Beckhoff loop never sees NaN).
  for (int i = 0; i < 2; ++i) cmd_[i] = std::isfinite(cmd[i]) ? cmd[i] : 0.0;
}

void Plant::step() {
  const double dt = 1.0 / p_.loop_rate_hz;
  const double decay = std::exp(-dt / p_.drive_time_constant_s);
  const double valve_max = p_.drive_max_speed_rad_s + p_.drive_dead_zone_rad_s;
  const WheelSpeeds w_old = wheel_;

  for (int i = 0; i < 2; ++i) {
    // Low-level loop (uses the drive's own encoder: the true speed).
    const double sp = cmd_[i];
    const double e = sp - wheel_[i];
    const double u_pi = p_.vel_feedforward * sp + p_.vel_kp * e + p_.vel_ki * integ_[i];
    const double u = u_pi + p_.dead_zone_compensation_rad_s * Sign(sp);
    const double valve = std::clamp(u, -valve_max, valve_max);
    // Anti-windup: conditional integration (not while saturated in the error's direction),
    // plus a clamp on the integral's contribution.
    const bool saturated = (u != valve) && (Sign(e) == Sign(u));
    if (!saturated) integ_[i] += e * dt;
    if (p_.vel_ki > 0.0) {
      const double lim = p_.vel_integral_limit_rad_s / p_.vel_ki;
      integ_[i] = std::clamp(integ_[i], -lim, lim);
    }
    valve_[i] = valve;

    // Hydraulic drive: dead zone, first-order lag (exact over dt), acceleration and speed limits.
    const double target = std::clamp(DeadZone(valve, p_.drive_dead_zone_rad_s),
                                     -p_.drive_max_speed_rad_s, p_.drive_max_speed_rad_s);
    double w = target + (wheel_[i] - target) * decay;
    const double dw_max = p_.drive_max_accel_rad_s2 * dt;
    w = wheel_[i] + std::clamp(w - wheel_[i], -dw_max, dw_max);
    wheel_[i] = std::clamp(w, -p_.drive_max_speed_rad_s, p_.drive_max_speed_rad_s);
  }

  // Skid-steer kinematics with slip, over the step's mean wheel speed (midpoint / RK2 in the
  // wheel speeds, exact in the pose for that constant twist).
  auto twist = [&](const WheelSpeeds& w, double* vx, double* vy, double* wz) {
    const double g = p_.wheel_radius_m * (1.0 - p_.longitudinal_slip);  // ground speed per rad/s
    *vx = g * (w[0] + w[1]) / 2.0;
    *wz = g * (w[0] - w[1]) / (2.0 * p_.half_track_m * p_.icr_expansion);
    *vy = p_.lateral_slip_gain * *vx * *wz;
  };
  double vx, vy, wz;
  twist((w_old + wheel_) / 2.0, &vx, &vy, &wz);
  pose_ = se2_step(pose_, vx, vy, wz, dt);

  twist(wheel_, &vx, &vy, &wz);
  const double ca = std::cos(pose_.z()), sa = std::sin(pose_.z());
  rate_ = Vec3(ca * vx - sa * vy, sa * vx + ca * vy, wz);

  ++steps_;
  t_ = static_cast<double>(steps_) / p_.loop_rate_hz;
  if (t_ >= static_cast<double>(vslam_captures_) / p_.vslam_rate_hz - 1e-9) capture_vslam();
}

void Plant::capture_vslam() {
  ++vslam_captures_;
  // Draw every random number whether or not the fix is dropped: the sequence stays aligned.
  const double nx = vslam_normal_(vslam_rng_), ny = vslam_normal_(vslam_rng_);
  const double na = vslam_normal_(vslam_rng_);
  const bool dropped = uniform_(vslam_rng_) < p_.vslam_dropout_probability;
  if (dropped) return;
  const int cap = static_cast<int>(pending_.size());
  if (pending_count_ == cap) {  // nobody polls: the oldest undelivered fix is lost, not the newest
    pending_head_ = (pending_head_ + 1) % cap;
    --pending_count_;
  }
  VslamFix f;
  f.capture_time_s = t_;
  f.delivery_time_s = t_ + p_.vslam_latency_s;
  // The recorded error is the SLAM's in the platform's frame: rotated by the true heading.
  const Vec3 e = p_.vslam_error_scale * vslam_error_.at(t_);
  const double ca = std::cos(pose_.z()), sa = std::sin(pose_.z());
  f.pose = Pose(pose_.x() + ca * e.x() - sa * e.y() + p_.vslam_position_noise_m * nx,
                pose_.y() + sa * e.x() + ca * e.y() + p_.vslam_position_noise_m * ny,
                wrap_angle(pose_.z() + e.z() + p_.vslam_heading_noise_rad * na));
  const int tail = (pending_head_ + pending_count_) % cap;
  pending_[tail] = f;
  ++pending_count_;
}

std::array<double, 4> Plant::measure_wheel_speeds() {
  const double s = p_.wheel_speed_noise_rad_s;
  std::array<double, 4> m;
  m[0] = wheel_[1] + s * normal_(rng_);  // FL
  m[1] = wheel_[0] + s * normal_(rng_);  // FR
  m[2] = wheel_[0] + s * normal_(rng_);  // RR
  m[3] = wheel_[1] + s * normal_(rng_);  // RL
  return m;
}

bool Plant::poll_vslam(VslamFix* fix) {
  if (pending_count_ == 0) return false;
  const VslamFix& f = pending_[pending_head_];
  if (t_ < f.delivery_time_s - 1e-9) return false;
  if (fix) *fix = f;
  pending_head_ = (pending_head_ + 1) % static_cast<int>(pending_.size());
  --pending_count_;
  return true;
}

}  // namespace skid
