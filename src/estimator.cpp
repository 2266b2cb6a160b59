// Pose and slip estimator: an EKF on SE(2) with the wheel odometry as input and delayed VSLAM
// fixes applied by buffer replay (docs/estimation.md).
#include "skid/estimator.hpp"
#include "skid/se2.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/LU>

#include "skid/check.hpp"

namespace skid {
namespace {

constexpr double kMaxRingSamples = 1e7;  // refuse absurd histories instead of a huge allocation
// A rate-limit step never spans more than this (a long wheel gap does not release a jump).
constexpr double kMaxSlipStepS = 0.1;

double step_toward(double from, double to, double max_step) {
  return from + std::clamp(to - from, -max_step, max_step);
}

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
  c.positive("position_noise_m", position_noise_m);
  c.positive("heading_noise_rad", heading_noise_rad);
  c.non_negative("speed_noise_m_per_sqrt_s", speed_noise_m_per_sqrt_s);
  c.non_negative("yaw_rate_noise_rad_per_sqrt_s", yaw_rate_noise_rad_per_sqrt_s);
  c.positive("gate_chi2", gate_chi2);
  c.at_least("max_rejected_in_row", max_rejected_in_row, 1);
  c.non_negative("radius_scale_walk_per_sqrt_s", radius_scale_walk_per_sqrt_s);
  c.non_negative("icr_expansion_walk_per_sqrt_s", icr_expansion_walk_per_sqrt_s);
  c.non_negative("lateral_slip_walk_per_sqrt_s", lateral_slip_walk_per_sqrt_s);
  c.positive("fix_bias_position_tau_s", fix_bias_position_tau_s);
  c.positive("fix_bias_heading_tau_s", fix_bias_heading_tau_s);
  c.non_negative("fix_bias_position_std_m", fix_bias_position_std_m);
  c.non_negative("fix_bias_heading_std_rad", fix_bias_heading_std_rad);
  return c.ok();
}

Estimator::Estimator(const PlatformParams& platform, const EstimatorParams& params)
    : platform_(platform), params_(params) {
  // A documented precondition, enforced once here at construction (not on the real-time path).
  std::string error;
  if (!params_.IsValid(&error)) throw std::invalid_argument(error);
  // One sample per wheel period over the history, plus the sample at either end.
  ring_.resize(static_cast<size_t>(std::ceil(params_.history_s * params_.wheel_rate_hz)) + 2);
  R_floor_ = Eigen::Vector2d(params_.position_noise_m, params_.heading_noise_rad).array().square();
  P0_.setZero();
  P0_.topLeftCorner<3, 3>() =
      Eigen::Vector3d(R_floor_[0], R_floor_[0], R_floor_[1]).asDiagonal();
  if (params_.adapt) {
    P0_(3, 3) = SlipLimits::kRadiusScaleStd * SlipLimits::kRadiusScaleStd;
    P0_(4, 4) = SlipLimits::kIcrStd * SlipLimits::kIcrStd;
    P0_(5, 5) = SlipLimits::kLateralStd * SlipLimits::kLateralStd;
  }
  const double bp = params_.fix_bias_position_std_m, bh = params_.fix_bias_heading_std_rad;
  bias_var_ = Eigen::Vector3d(bp * bp, bp * bp, bh * bh);
  bias_rate_ = Eigen::Vector3d(1.0 / params_.fix_bias_position_tau_s,
                               1.0 / params_.fix_bias_position_tau_s,
                               1.0 / params_.fix_bias_heading_tau_s);
  P0_.bottomRightCorner<3, 3>() = bias_var_.asDiagonal();
  reset();
}

void Estimator::reset() {
  head_ = count_ = 0;
  has_fix_ = false;
  fix_t_ = cur_t_ = 0.0;
  R_ = P0_.topLeftCorner<3, 3>();
  noise_mean_ = R_floor_;
  const ModelSlip nominal;
  s_.setZero();
  s_[3] = nominal.radius_scale;
  s_[4] = nominal.icr_expansion;
  s_[5] = nominal.lateral_slip_gain;
  P_ = P0_;
  fix_s_ = s_;
  fix_P_ = P_;
  last_wheel_t_ = -1.0;
  last_w_ = WheelSpeeds::Zero();
  slip_out_ = nominal;
  fixes_older_than_history_ = fixes_used_ = fixes_rejected_ = gate_resets_ = 0;
  rejected_in_row_ = 0;
  longest_gated_run_ = 0;
  longest_gated_run_s_ = 0.0;
  last_chi2_ = 0.0;
  has_prev_fix_ = false;
}

Estimator::Sample& Estimator::at(int k) {
  const int cap = static_cast<int>(ring_.size());
  return ring_[(head_ - count_ + k + cap) % cap];
}

const Estimator::Sample& Estimator::at(int k) const {
  const int cap = static_cast<int>(ring_.size());
  return ring_[(head_ - count_ + k + cap) % cap];
}

int Estimator::newest_at_or_before(double t_s) const {
  // First sample after t_s, minus one.
  int lo = 0, hi = count_;
  while (lo < hi) {
    const int mid = (lo + hi) / 2;
    if (at(mid).t > t_s) hi = mid; else lo = mid + 1;
  }
  return lo - 1;
}

ModelSlip Estimator::filter_slip() const {
  ModelSlip m;
  m.radius_scale = s_[3];
  m.icr_expansion = s_[4];
  m.lateral_slip_gain = s_[5];
  return m;
}

void Estimator::predict(State* s, Covariance* P, const WheelSpeeds& w, double dt_s) const {
  // The plant's slip model (skid/model.hpp ModelSlip): v = sv v0, wz = sv w0 / chi, vy = kl v wz.
  const double r = platform_.wheel_radius_m, c = platform_.half_track_m;
  const double v0 = 0.5 * r * (w[0] + w[1]), w0 = 0.5 * r / c * (w[0] - w[1]);
  const double sv = (*s)[3], chi = (*s)[4], kl = (*s)[5];
  const double v = sv * v0, wz = sv * w0 / chi, vy = kl * v * wz;
  const double a_mid = (*s)[2] + 0.5 * wz * dt_s;  // first-order Jacobian at the mid heading
  const Pose x = se2_step(s->head<3>(), v, vy, wz, dt_s);
  s->head<3>() = x;
  if (P == nullptr) {
    s->tail<3>() = s->tail<3>().cwiseProduct((-dt_s * bias_rate_).array().exp().matrix());
    return;
  }
  const double ca = std::cos(a_mid), sa = std::sin(a_mid);
  // Body-velocity derivatives with respect to [sv, chi, kl].
  const Eigen::RowVector3d dv(v0, 0.0, 0.0);
  const Eigen::RowVector3d dwz(w0 / chi, -wz / chi, 0.0);
  const Eigen::RowVector3d dvy(2.0 * vy / sv, -vy / chi, v * wz);
  // The pose and slip (the first 6 states) by their Jacobian F; the fix bias decays by phi on
  // its own (Gauss-Markov, exact over dt): the products by blocks, not the full 9 x 9.
  Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity();
  F(0, 2) = dt_s * (-sa * v - ca * vy);
  F(1, 2) = dt_s * (ca * v - sa * vy);
  F.block<1, 3>(0, 3) = dt_s * (ca * dv - sa * dvy);
  F.block<1, 3>(1, 3) = dt_s * (sa * dv + ca * dvy);
  F.block<1, 3>(2, 3) = dt_s * dwz;
  const Eigen::Vector3d phi = (-dt_s * bias_rate_).array().exp();
  s->tail<3>() = s->tail<3>().cwiseProduct(phi);
  Covariance Pn;
  Pn.topLeftCorner<6, 6>() = F * P->topLeftCorner<6, 6>() * F.transpose();
  Pn.topRightCorner<6, 3>() = (F * P->topRightCorner<6, 3>()) * phi.asDiagonal();
  Pn.bottomLeftCorner<3, 6>() = Pn.topRightCorner<6, 3>().transpose();
  Pn.bottomRightCorner<3, 3>() =
      phi.asDiagonal() * P->bottomRightCorner<3, 3>() * phi.asDiagonal();
  Pn.bottomRightCorner<3, 3>().diagonal() +=
      (Eigen::Vector3d::Ones() - phi.cwiseProduct(phi)).cwiseProduct(bias_var_);
  const double qv = params_.speed_noise_m_per_sqrt_s, qw = params_.yaw_rate_noise_rad_per_sqrt_s;
  // Isotropic body-velocity noise stays isotropic in the world frame.
  Pn(0, 0) += qv * qv * dt_s;
  Pn(1, 1) += qv * qv * dt_s;
  Pn(2, 2) += qw * qw * dt_s;
  if (params_.adapt) {
    const double walk[3] = {params_.radius_scale_walk_per_sqrt_s,
                            params_.icr_expansion_walk_per_sqrt_s,
                            params_.lateral_slip_walk_per_sqrt_s};
    for (int i = 0; i < 3; ++i) {
      const int j = 3 + i;
      Pn(j, j) += walk[i] * walk[i] * dt_s;
      // At rest the slip is unobservable: its variance never grows past the prior.
      if (Pn(j, j) > P0_(j, j)) {
        const double f = std::sqrt(P0_(j, j) / Pn(j, j));
        Pn.row(j) *= f;
        Pn.col(j) *= f;
      }
    }
  }
  *P = Pn;
}

void Estimator::propagate(State* s, Covariance* P, double from_s, double to_s) const {
  if (!(to_s > from_s) || count_ == 0) return;
  // Interval (t[k-1], t[k]] moves with the mean of its end samples (trapezoid), unless the gap
  // is too long to trust. First interval ending after from_s:
  for (int k = std::max(1, newest_at_or_before(from_s) + 1); k < count_; ++k) {
    const Sample& a = at(k - 1);
    const Sample& b = at(k);
    if (a.t >= to_s) break;
    if (b.t - a.t > params_.max_odometry_gap_s) continue;
    const double t0 = std::max(a.t, from_s), t1 = std::min(b.t, to_s);
    if (t1 > t0) predict(s, P, 0.5 * (a.w + b.w), t1 - t0);
  }
  // Beyond the newest sample: hold its speeds, for at most the gap limit.
  const double start = std::max(from_s, last_wheel_t_);
  const double end = std::min(to_s, last_wheel_t_ + params_.max_odometry_gap_s);
  if (end > start) predict(s, P, last_w_, end - start);
}

void Estimator::bound_slip(State* s, Covariance* P) const {
  (void)P;
  (*s)[3] = std::clamp((*s)[3], SlipLimits::kRadiusScaleMin, SlipLimits::kRadiusScaleMax);
  (*s)[4] = std::clamp((*s)[4], SlipLimits::kIcrMin, SlipLimits::kIcrMax);
  (*s)[5] = std::clamp((*s)[5], SlipLimits::kLateralMin, SlipLimits::kLateralMax);
}

void Estimator::update_slip_output(double dt_s) {
  if (!params_.adapt || !has_fix_) return;
  const double dt = std::min(std::max(dt_s, 0.0), kMaxSlipStepS);
  slip_out_.radius_scale =
      step_toward(slip_out_.radius_scale, s_[3], SlipLimits::kRadiusScaleRatePerS * dt);
  slip_out_.icr_expansion = step_toward(slip_out_.icr_expansion, s_[4], SlipLimits::kIcrRatePerS * dt);
  slip_out_.lateral_slip_gain =
      step_toward(slip_out_.lateral_slip_gain, s_[5], SlipLimits::kLateralRatePerS * dt);
}

bool Estimator::add_wheel_speeds(double t_s, const WheelSpeeds& w) {
  if (!std::isfinite(t_s) || !w.allFinite()) return false;
  if (count_ > 0 && !(t_s > last_wheel_t_)) return false;
  // Keep the filter current incrementally (the same rule as propagate()).
  if (has_fix_ && t_s > cur_t_) {
    const double dt = t_s - cur_t_;
    if (count_ > 0 && t_s - last_wheel_t_ <= params_.max_odometry_gap_s) {
      predict(&s_, &P_, 0.5 * (last_w_ + w), dt);
    } else {
      predict(&s_, &P_, WheelSpeeds::Zero(), dt);  // not integrated; the uncertainty still grows
    }
    cur_t_ = t_s;
    update_slip_output(dt);
  }
  const int cap = static_cast<int>(ring_.size());
  Sample& slot = ring_[head_];
  slot.t = t_s;
  slot.w = w;
  slot.s = s_;
  slot.P = P_;
  head_ = (head_ + 1) % cap;
  if (count_ < cap) ++count_;
  last_wheel_t_ = t_s;
  last_w_ = w;
  return true;
}

void Estimator::init_at_fix(const Pose& fix) {
  // The fix alone: pose = fix - bias - noise with the bias at its prior (zero, variance B), so
  // the pose's covariance is R + B and the pose and the bias are anticorrelated (-B). The slip
  // keeps its estimate, uncorrelated with both.
  s_.head<3>() = fix;
  s_.tail<3>().setZero();
  const Eigen::Matrix3d B = bias_var_.asDiagonal();
  P_.topRows<3>().setZero();
  P_.leftCols<3>().setZero();
  P_.bottomRows<3>().setZero();
  P_.rightCols<3>().setZero();
  P_.topLeftCorner<3, 3>() = R_ + B;
  P_.topRightCorner<3, 3>() = -B;
  P_.bottomLeftCorner<3, 3>() = -B;
  P_.bottomRightCorner<3, 3>() = B;
}

void Estimator::learn_fix_noise(double tc, const Pose& z, const Pose& x) {
  const double gap_s = tc - prev_fix_t_;
  if (!params_.adapt_fix_noise || !has_prev_fix_ || !(gap_s > 0.0) ||
      gap_s > FixNoiseLearning::kMaxGapS)
    return;
  // The fixes' displacement minus the odometry's (FixNoiseLearning): twice the fix noise.
  Eigen::Vector3d d = (z - prev_fix_z_) - (x - prev_fix_state_);
  d[2] = wrap_angle(d[2]);
  const double clip = FixNoiseLearning::kClip;
  const Eigen::Vector2d e(std::min(0.25 * d.head<2>().squaredNorm(), clip * R_(0, 0)),
                          std::min(0.5 * d[2] * d[2], clip * R_(2, 2)));
  noise_mean_ += FixNoiseLearning::kRate * (e - noise_mean_);
  Eigen::Vector2d r = R_floor_;
  for (int i = 0; i < 2; ++i) {
    if (noise_mean_[i] > FixNoiseLearning::kEngage * R_floor_[i]) r[i] = noise_mean_[i];
  }
  R_.diagonal() << r[0], r[0], r[1];
}

void Estimator::remember_fix(double tc, const Pose& z, const Pose& x) {
  has_prev_fix_ = true;
  prev_fix_t_ = tc;
  prev_fix_z_ = z;
  prev_fix_state_ = x;
}

bool Estimator::add_pose(double capture_t_s, const Pose& pose) {
  if (!std::isfinite(capture_t_s) || !pose.allFinite()) return false;
  if (has_fix_ && !(capture_t_s > fix_t_)) return false;  // older or repeated fix
  double tc = capture_t_s;
  if (count_ == static_cast<int>(ring_.size()) && tc < at(0).t) {
    ++fixes_older_than_history_;
    tc = at(0).t;  // applied at the oldest sample: the motion before it is gone
    if (has_fix_ && !(tc > fix_t_)) return false;
  }

  Pose z = pose;
  if (!has_fix_) {
    // First fix: the pose starts there, the slip at its prior.
    s_ = fix_s_;
    P_ = P0_;
    init_at_fix(z);
  } else {
    // Prior at the capture time: from the newest stored state at or before it that already
    // holds the previous fix (replay never starts before that fix).
    const int k = newest_at_or_before(tc);
    double from = fix_t_;
    State s = fix_s_;
    Covariance P = fix_P_;
    if (k >= 0 && at(k).t > fix_t_) {
      from = at(k).t;
      s = at(k).s;
      P = at(k).P;
    }
    propagate(&s, &P, from, tc);
    // The fix measures pose + bias: H = [I3 0 I3].
    const Pose h = s.head<3>() + s.tail<3>();
    z.z() = unwrap_near(z.z(), h.z());  // keep alpha continuous
    Eigen::Vector3d y = z - h;
    learn_fix_noise(tc, z, h);  // before the gate: a too small R would hide the noise
    const Eigen::Matrix<double, kStates, 3> PHt = P.leftCols<3>() + P.rightCols<3>();
    const Eigen::Matrix3d S = PHt.topRows<3>() + PHt.bottomRows<3>() + R_;
    const Eigen::Matrix3d S_inv = S.inverse();
    last_chi2_ = y.dot(S_inv * y);
    const bool gated = !(last_chi2_ <= params_.gate_chi2);
    remember_fix(tc, z, h);  // the prior; replaced by the posterior if the fix is used
    if (gated) {
      ++fixes_rejected_;
      longest_gated_run_ = std::max<long>(longest_gated_run_, rejected_in_row_ + 1);
      longest_gated_run_s_ = std::max(longest_gated_run_s_, tc - fix_t_);
      if (++rejected_in_row_ < params_.max_rejected_in_row) return false;  // state unchanged
    }
    s_ = s;
    P_ = P;
    if (gated) {
      // The filter has lost the platform (or the map jumped): restart the pose at the fix.
      ++gate_resets_;
      init_at_fix(z);
    } else {
      // Kalman update with H = [I3 0 I3], Joseph form (stays symmetric positive semi-definite).
      const Eigen::Matrix<double, kStates, 3> K = PHt * S_inv;
      s_ += K * y;
      Covariance IKH = Covariance::Identity();
      IKH.leftCols<3>() -= K;
      IKH.rightCols<3>() -= K;
      P_ = IKH * P * IKH.transpose() + K * R_ * K.transpose();
      bound_slip(&s_, &P_);
    }
  }
  rejected_in_row_ = 0;
  ++fixes_used_;
  remember_fix(tc, z, s_.head<3>() + s_.tail<3>());
  has_fix_ = true;
  fix_t_ = tc;
  fix_s_ = s_;
  fix_P_ = P_;
  cur_t_ = tc;
  // Replay the odometry recorded after the capture time, rewriting the stored states.
  for (int k = std::max(0, newest_at_or_before(tc) + 1); k < count_; ++k) {
    Sample& b = at(k);
    if (k > 0) {
      const Sample& a = at(k - 1);
      const double dt = b.t - std::max(a.t, cur_t_);
      if (b.t - a.t <= params_.max_odometry_gap_s) {
        predict(&s_, &P_, 0.5 * (a.w + b.w), dt);
      } else {
        predict(&s_, &P_, WheelSpeeds::Zero(), dt);
      }
    }
    cur_t_ = b.t;
    b.s = s_;
    b.P = P_;
  }
  return true;
}

Pose Estimator::estimate(double t_s) const {
  if (!has_fix_) return Pose::Zero();
  if (!std::isfinite(t_s)) return s_.head<3>();
  if (t_s <= fix_t_) return fix_s_.head<3>();
  State s = s_;
  if (t_s < cur_t_) {
    const int k = newest_at_or_before(t_s);
    double from = fix_t_;
    s = fix_s_;
    if (k >= 0 && at(k).t > fix_t_) {
      from = at(k).t;
      s = at(k).s;
    }
    propagate(&s, nullptr, from, t_s);
    return s.head<3>();
  }
  if (count_ == 0) return s.head<3>();
  // Past the newest wheel sample: hold its speeds for at most the gap limit.
  const double end = std::min(t_s, last_wheel_t_ + params_.max_odometry_gap_s);
  if (end > cur_t_) predict(&s, nullptr, last_w_, end - cur_t_);
  return s.head<3>();
}

}  // namespace skid
