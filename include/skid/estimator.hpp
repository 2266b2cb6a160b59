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
  bool IsValid(std::string* error) const;
};

class Estimator {
 public:
  Estimator(const PlatformParams& platform, const EstimatorParams& params);

  // Measured side wheel speeds [right, left] rad/s sampled at t_s (monotonic).
  void add_wheel_speeds(double t_s, const WheelSpeeds& w);
  // A VSLAM fix captured at capture_t_s (it arrives later: latency). Older fixes than the newest
  // accepted one are ignored (returns false), as are non-finite ones.
  bool add_pose(double capture_t_s, const Pose& pose);

  bool has_pose() const { return has_fix_; }
  // Pose at t_s: the newest fix moved forward by the odometry from its capture time to t_s.
  Pose estimate(double t_s) const;
  double last_fix_capture_s() const { return fix_t_; }
  double last_wheel_time_s() const { return last_wheel_t_; }
  WheelSpeeds last_wheel_speeds() const { return last_w_; }
  void reset();

 private:
  Model model_;
  EstimatorParams params_;
  struct Sample { double t; WheelSpeeds w; };
  std::vector<Sample> ring_;  // preallocated
  int head_ = 0, count_ = 0;
  bool has_fix_ = false;
  double fix_t_ = 0.0;
  Pose fix_pose_ = Pose::Zero();
  // Pose at the newest wheel sample, propagated from the fix (kept current incrementally).
  Pose odom_pose_ = Pose::Zero();
  double last_wheel_t_ = -1.0;
  WheelSpeeds last_w_ = WheelSpeeds::Zero();
};

}  // namespace skid
