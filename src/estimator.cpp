// Pose estimator: latest VSLAM fix + wheel odometry replayed from the fix's capture time.
#include "skid/estimator.hpp"
#include "skid/se2.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "skid/check.hpp"

namespace skid {
namespace {

constexpr double kMaxRingSamples = 1e7;  // refuse absurd histories instead of a huge allocation

}  // namespace

bool EstimatorParams::IsValid(std::string* error) const {
  Check c("estimator", error);
  c.positive("history_s", history_s);
  c.at_least("wheel_rate_hz", wheel_rate_hz, 1);
  if (c.ok()) {
    c.require("history_s", history_s * wheel_rate_hz <= kMaxRingSamples,
              "<= 1e7 / estimator.wheel_rate_hz", history_s);
  }
  c.positive("max_odometry_gap_s", max_odometry_gap_s);
  c.range("fix_gain", fix_gain, 0.0, 1.0, /*lo_open=*/true);
  return c.ok();
}

Estimator::Estimator(const PlatformParams& platform, const EstimatorParams& params)
    : model_(platform), params_(params) {
  // A documented precondition, enforced once here at construction (not on the real-time path).
  std::string error;
  if (!params_.IsValid(&error)) throw std::invalid_argument(error);
  // One sample per wheel period over the history, plus the sample at either end.
  ring_.resize(static_cast<size_t>(std::ceil(params_.history_s * params_.wheel_rate_hz)) + 2);
}

void Estimator::reset() {
  head_ = count_ = 0;
  has_fix_ = false;
  fix_t_ = 0.0;
  fix_pose_ = odom_pose_ = Pose::Zero();
  odom_t_ = 0.0;
  last_wheel_t_ = -1.0;
  last_w_ = WheelSpeeds::Zero();
  fixes_older_than_history_ = 0;
}

const Estimator::Sample& Estimator::at(int k) const {
  const int cap = static_cast<int>(ring_.size());
  return ring_[(head_ - count_ + k + cap) % cap];
}

Pose Estimator::advance(const Pose& x, const WheelSpeeds& w, double dt_s) const {
  // Exact SE(2) motion for the constant twist J w over dt_s.
  const Vec2 tw = model_.twist(w);
  return se2_step(x, tw[0], 0.0, tw[1], dt_s);
}

Pose Estimator::propagate(Pose x, double from_s, double to_s) const {
  if (!(to_s > from_s) || count_ == 0) return x;
  // Interval (t[k-1], t[k]] moves with the mean of its end samples (trapezoid), unless the gap
  // is too long to trust. First interval ending after from_s:
  int lo = 1, hi = count_;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (at(mid).t > from_s) hi = mid; else lo = mid + 1;
  }
  for (int k = lo; k < count_; ++k) {
    const Sample& a = at(k - 1);
    const Sample& b = at(k);
    if (a.t >= to_s) break;
    if (b.t - a.t > params_.max_odometry_gap_s) continue;
    const double t0 = std::max(a.t, from_s), t1 = std::min(b.t, to_s);
    if (t1 > t0) x = advance(x, 0.5 * (a.w + b.w), t1 - t0);
  }
  // Beyond the newest sample: hold its speeds, for at most the gap limit.
  const double start = std::max(from_s, last_wheel_t_);
  const double end = std::min(to_s, last_wheel_t_ + params_.max_odometry_gap_s);
  if (end > start) x = advance(x, last_w_, end - start);
  return x;
}

bool Estimator::add_wheel_speeds(double t_s, const WheelSpeeds& w) {
  if (!std::isfinite(t_s) || !w.allFinite()) return false;
  if (count_ > 0 && !(t_s > last_wheel_t_)) return false;
  // Keep the pose current incrementally (the same rule as propagate()).
  if (has_fix_ && t_s > odom_t_) {
    if (count_ > 0 && t_s - last_wheel_t_ <= params_.max_odometry_gap_s)
      odom_pose_ = advance(odom_pose_, 0.5 * (last_w_ + w), t_s - odom_t_);
    odom_t_ = t_s;
  }
  const int cap = static_cast<int>(ring_.size());
  ring_[head_] = Sample{t_s, w};
  head_ = (head_ + 1) % cap;
  if (count_ < cap) ++count_;
  last_wheel_t_ = t_s;
  last_w_ = w;
  return true;
}

bool Estimator::add_pose(double capture_t_s, const Pose& pose) {
  if (!std::isfinite(capture_t_s) || !pose.allFinite()) return false;
  if (has_fix_ && !(capture_t_s > fix_t_)) return false;  // older or repeated fix
  Pose fix = pose;
  // Keep alpha continuous: the representative nearest the odometry heading at capture time.
  if (has_fix_) {
    const Pose prior = estimate(capture_t_s);
    fix.z() = unwrap_near(fix.z(), prior.z());
    if (params_.fix_gain < 1.0) fix = prior + params_.fix_gain * (fix - prior);
  }
  if (count_ == static_cast<int>(ring_.size()) && capture_t_s < at(0).t)
    ++fixes_older_than_history_;
  has_fix_ = true;
  fix_t_ = capture_t_s;
  fix_pose_ = fix;
  if (count_ > 0 && last_wheel_t_ > capture_t_s) {
    odom_pose_ = propagate(fix, capture_t_s, last_wheel_t_);
    odom_t_ = last_wheel_t_;
  } else {
    odom_pose_ = fix;
    odom_t_ = capture_t_s;
  }
  return true;
}

Pose Estimator::estimate(double t_s) const {
  if (!has_fix_) return Pose::Zero();
  if (!std::isfinite(t_s)) return odom_pose_;
  if (t_s <= fix_t_) return fix_pose_;
  if (t_s < odom_t_) return propagate(fix_pose_, fix_t_, t_s);
  if (count_ == 0) return odom_pose_;
  // Past the newest wheel sample: hold its speeds for at most the gap limit.
  const double end = std::min(t_s, last_wheel_t_ + params_.max_odometry_gap_s);
  return end > odom_t_ ? advance(odom_pose_, last_w_, end - odom_t_) : odom_pose_;
}

}  // namespace skid
