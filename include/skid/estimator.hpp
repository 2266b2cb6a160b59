// Pose at the control rate: newest VSLAM fix, latency-compensated by replaying the wheel odometry
// recorded since the fix was captured, then odometry up to now. Fixed-capacity buffers.
#pragma once
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/types.hpp"

namespace skid {

struct EstimatorParams {
  double history_s = 2.0;            // odometry kept for latency compensation (> VSLAM latency)
  int wheel_rate_hz = 1000;          // sizes the history ring
  double max_odometry_gap_s = 0.05;  // a longer gap between wheel samples is not integrated
  // Weight of a new fix against the odometry-propagated estimate at its capture time, in (0, 1]:
  // 1 takes the fix as is (the paper's scheme); smaller values low-pass the VSLAM noise.
  double fix_gain = 0.2;  // measured: ~1/3 less closed-loop velocity RMS (README)
  bool IsValid(std::string* error) const;
};

// Before the first accepted fix has_pose() is false and estimate() returns the zero pose (nothing
// is known yet); wheel samples are still recorded so that the first fix is compensated too.
// After a fix, estimate(t) = the fix moved forward by the odometry (Model::twist, no dead zone:
// wheel samples are trapezoid-integrated, exact on SE(2) per interval) from its capture time to
// t; beyond the newest wheel sample the last twist is held for at most max_odometry_gap_s.
// A fix's heading is unwrapped near the odometry heading at its capture time (alpha continuous).
// No allocation after construction.
class Estimator {
 public:
  // Preconditions: platform.IsValid() (asserted by Model) and params.IsValid(); invalid params
  // throw std::invalid_argument with IsValid's message.
  Estimator(const PlatformParams& platform, const EstimatorParams& params);

  // Measured side wheel speeds [right, left] rad/s sampled at t_s (strictly increasing).
  // Non-finite or non-increasing samples are rejected (false, not recorded).
  bool add_wheel_speeds(double t_s, const WheelSpeeds& w);
  // A VSLAM fix captured at capture_t_s (it arrives later: latency). Older fixes than the newest
  // accepted one are ignored (returns false), as are non-finite ones.
  bool add_pose(double capture_t_s, const Pose& pose);

  bool has_pose() const { return has_fix_; }
  // Pose at t_s: the newest fix moved forward by the odometry from its capture time to t_s
  // (t_s before the capture time gives the fix itself).
  Pose estimate(double t_s) const;
  double last_fix_capture_s() const { return fix_t_; }
  double last_wheel_time_s() const { return last_wheel_t_; }
  WheelSpeeds last_wheel_speeds() const { return last_w_; }
  // Fixes captured before the oldest sample of a full ring (history too short: only partly
  // compensated).
  long fixes_older_than_history() const { return fixes_older_than_history_; }
  int capacity() const { return static_cast<int>(ring_.size()); }
  void reset();

 private:
  Model model_;
  EstimatorParams params_;
  struct Sample { double t; WheelSpeeds w; };
  std::vector<Sample> ring_;  // preallocated
  int head_ = 0, count_ = 0;  // head_: next write slot
  bool has_fix_ = false;
  double fix_t_ = 0.0;
  Pose fix_pose_ = Pose::Zero();
  // Pose at odom_t_ = max(fix capture, newest wheel sample), propagated from the fix
  // incrementally.
  Pose odom_pose_ = Pose::Zero();
  double odom_t_ = 0.0;
  double last_wheel_t_ = -1.0;
  WheelSpeeds last_w_ = WheelSpeeds::Zero();
  long fixes_older_than_history_ = 0;

  const Sample& at(int k) const;  // k = 0: oldest
  Pose propagate(Pose x, double from_s, double to_s) const;
  Pose advance(const Pose& x, const WheelSpeeds& w, double dt_s) const;
};

}  // namespace skid
