// Pose and slip at the control rate: an extended Kalman filter on SE(2) driven by the 1 kHz wheel
// odometry, corrected by delayed VSLAM fixes through buffer replay, with chi-square gating. The
// slip states feed the controller's model (offset-free tracking). docs/estimation.md has the model,
// the noise defaults and the measurements behind them. Fixed-capacity buffers, no allocation after
// construction.
#pragma once
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "skid/model.hpp"
#include "skid/types.hpp"

namespace skid {

struct EstimatorParams {
  double history_s = 2.0;            // odometry kept for latency compensation (> VSLAM latency)
  int wheel_rate_hz = 1000;          // sizes the history ring
  double max_odometry_gap_s = 0.05;  // a longer gap between wheel samples is not integrated
  // Measurement noise of a VSLAM fix (std): the simulated plant's documented VSLAM noise.
  double position_noise_m = 0.01;
  double heading_noise_rad = 0.003;
  // Learn the fix noise from the fixes (FixNoiseLearning: fix-to-fix displacement against the
  // odometry): the two values above are then the floor, raised while the fixes are clearly
  // noisier. false: the configured values, fixed.
  bool adapt_fix_noise = true;
  // Process noise: white body-velocity and yaw-rate errors the odometry model misses (density,
  // std over one second). docs/estimation.md: chosen by closed-loop measurement.
  double speed_noise_m_per_sqrt_s = 0.002;
  double yaw_rate_noise_rad_per_sqrt_s = 0.001;
  // Innovation gate: squared Mahalanobis distance of a fix (3 dof); 16.27 rejects 0.1 % of
  // consistent fixes. After max_rejected_in_row rejections in a row the pose restarts at the fix.
  double gate_chi2 = 16.27;
  int max_rejected_in_row = 20;
  // Online slip estimation (ModelSlip in the filter state). false: the slip stays nominal.
  bool adapt = true;
  // Random walk of the slip states (std over one second): how fast the ground may change.
  double radius_scale_walk_per_sqrt_s = 0.002;
  double icr_expansion_walk_per_sqrt_s = 0.01;
  double lateral_slip_walk_per_sqrt_s = 0.005;
  // The fix's time-correlated error (docs/estimation.md, "Biased SLAM"): a first-order
  // Gauss-Markov bias on the fix's x, y (world frame) and heading, each with its time constant
  // and stationary std. A real SLAM's error is mostly slow (docs/vslam-error.md); modelled as
  // white it fails the gate for seconds. Both std 0: no bias (the fix error is white).
  double fix_bias_position_tau_s = 60.0;
  double fix_bias_position_std_m = 0.0;
  double fix_bias_heading_tau_s = 300.0;
  double fix_bias_heading_std_rad = 0.0;
  bool IsValid(std::string* error) const;
  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  template <typename F>
  void for_each_field(F&& f) {
    f("history_s", &history_s);
    f("wheel_rate_hz", &wheel_rate_hz);
    f("max_odometry_gap_s", &max_odometry_gap_s);
    f("position_noise_m", &position_noise_m);
    f("heading_noise_rad", &heading_noise_rad);
    f("adapt_fix_noise", &adapt_fix_noise);
    f("speed_noise_m_per_sqrt_s", &speed_noise_m_per_sqrt_s);
    f("yaw_rate_noise_rad_per_sqrt_s", &yaw_rate_noise_rad_per_sqrt_s);
    f("gate_chi2", &gate_chi2);
    f("max_rejected_in_row", &max_rejected_in_row);
    f("adapt", &adapt);
    f("radius_scale_walk_per_sqrt_s", &radius_scale_walk_per_sqrt_s);
    f("icr_expansion_walk_per_sqrt_s", &icr_expansion_walk_per_sqrt_s);
    f("lateral_slip_walk_per_sqrt_s", &lateral_slip_walk_per_sqrt_s);
    f("fix_bias_position_tau_s", &fix_bias_position_tau_s);
    f("fix_bias_position_std_m", &fix_bias_position_std_m);
    f("fix_bias_heading_tau_s", &fix_bias_heading_tau_s);
    f("fix_bias_heading_std_rad", &fix_bias_heading_std_rad);
  }
};

// Documented bounds and rates of the slip handed to the controller (docs/estimation.md): the
// filter's slip states are projected onto the bounds; model_slip() follows them at most at the
// rates. The bounds hold every plant of the random-plant ranges with margin.
struct SlipLimits {
  static constexpr double kRadiusScaleMin = 0.85, kRadiusScaleMax = 1.15;
  static constexpr double kIcrMin = 0.8, kIcrMax = 2.5;
  static constexpr double kLateralMin = -0.1, kLateralMax = 0.4;
  static constexpr double kRadiusScaleRatePerS = 0.01;
  static constexpr double kIcrRatePerS = 0.1;
  static constexpr double kLateralRatePerS = 0.02;
  // Prior std of the slip states (the filter starts at the nominal ModelSlip).
  static constexpr double kRadiusScaleStd = 0.05, kIcrStd = 0.4, kLateralStd = 0.1;
};

// The fix noise learnt from the fixes (docs/estimation.md, "Fix noise"). Per fix, the
// displacement since the previous fix minus the odometry's displacement over the same interval
// (the filter's prediction between the two capture times): d = n_k - n_(k-1) + the odometry's
// error over one fix period, so E[|d_xy|^2] / 4 and E[d_alpha^2] / 2 are the fix noise variances
// (the odometry's error over 50 ms, below 1 mm and 1.5 mrad even with the slip unknown, is left
// in). Unlike the innovation, d does not grow with a drifting or mis-modelled odometry, so the
// filter does not mistake its own model error for noise. The running mean over about 1 / kRate
// fixes replaces the configured R once it exceeds kEngage times it (the configured value is the
// floor). Each sample is clipped at kClip times the noise in use, so one outlier (two samples)
// moves the mean by at most 2 kRate kClip = 0.18 of R: below kEngage, R unchanged.
struct FixNoiseLearning {
  static constexpr double kRate = 0.01;    // ~100 fixes, 5 s at 20 Hz
  static constexpr double kEngage = 1.5;   // >= 4 std of the mean above the floor if consistent
  static constexpr double kClip = 9.0;     // P(consistent sample clipped): e^-9 (position)
  static constexpr double kMaxGapS = 0.2;  // longer between fixes: the odometry's error counts
};

// Before the first accepted fix has_pose() is false and estimate() returns the zero pose (nothing
// is known yet); wheel samples are still recorded so that the first fix is compensated too.
// State s = [x, y, alpha, sv, chi, kl, bx, by, balpha] (ModelSlip's fields, then the fix bias:
// a fix measures the pose plus the bias); alpha is continuous (a fix's heading is unwrapped near
// the prediction). Between fixes the mean moves exactly on SE(2) for the
// trapezoid wheel speeds of each interval (skid/se2.hpp); beyond the newest wheel sample the last
// twist is held for at most max_odometry_gap_s.
class Estimator {
 public:
  static constexpr int kStates = 9;
  using State = Eigen::Matrix<double, kStates, 1>;
  using Covariance = Eigen::Matrix<double, kStates, kStates>;

  // Preconditions: platform.IsValid() (asserted by Model) and params.IsValid(); invalid params
  // throw std::invalid_argument with IsValid's message.
  Estimator(const PlatformParams& platform, const EstimatorParams& params);

  // Measured side wheel speeds [right, left] rad/s sampled at t_s (strictly increasing).
  // Non-finite or non-increasing samples are rejected (false, not recorded).
  bool add_wheel_speeds(double t_s, const WheelSpeeds& w);
  // A VSLAM fix captured at capture_t_s (it arrives later: latency). True when the filter used
  // it. False: non-finite, not newer than the newest used fix, or rejected by the gate
  // (fixes_rejected() counts those).
  bool add_pose(double capture_t_s, const Pose& pose);

  bool has_pose() const { return has_fix_; }
  // Pose at t_s (t_s at or before the newest used fix's capture time gives the filter's pose
  // there).
  Pose estimate(double t_s) const;
  // The current filter state and covariance (at the newest wheel sample or fix).
  const State& state() const { return s_; }
  const Covariance& covariance() const { return P_; }
  // Slip for the controller's model: the filter's slip, rate-limited (nominal when adapt is off).
  const ModelSlip& model_slip() const { return slip_out_; }
  // Slip as the filter currently estimates it (bounded, not rate-limited).
  ModelSlip filter_slip() const;
  // The fix bias as the filter estimates it [x m, y m, heading rad] (zero without it).
  Pose fix_bias() const { return s_.tail<3>(); }

  double last_fix_capture_s() const { return fix_t_; }
  double last_wheel_time_s() const { return last_wheel_t_; }
  WheelSpeeds last_wheel_speeds() const { return last_w_; }
  // Fixes captured before the oldest sample of a full ring (history too short: applied at the
  // oldest sample).
  long fixes_older_than_history() const { return fixes_older_than_history_; }
  long fixes_used() const { return fixes_used_; }
  long fixes_rejected() const { return fixes_rejected_; }
  // Restarts of the pose at a fix after max_rejected_in_row rejections in a row.
  long gate_resets() const { return gate_resets_; }
  // The longest run of gated fixes in a row since construction or reset() (a gate restart ends
  // a run too), and the longest time the gate kept the filter on odometry alone: the capture
  // time of a gated fix minus that of the newest used fix before it. Consistent fixes are gated
  // one in a thousand (gate_chi2), so long runs mean a biased or jumping VSLAM
  // (docs/estimation.md).
  long longest_gated_run() const { return longest_gated_run_; }
  double longest_gated_run_s() const { return longest_gated_run_s_; }
  // Squared Mahalanobis distance of the last fix's innovation (gated or not).
  double last_innovation_chi2() const { return last_chi2_; }
  // The fix noise in use [position m, heading rad] (std): the configured values or, with
  // adapt_fix_noise, the larger noise learnt from the fixes (FixNoiseLearning).
  Eigen::Vector2d fix_noise_std() const {
    return Eigen::Vector2d(std::sqrt(R_(0, 0)), std::sqrt(R_(2, 2)));
  }
  int capacity() const { return static_cast<int>(ring_.size()); }
  void reset();

 private:
  struct Sample {
    double t;
    WheelSpeeds w;
    State s;       // filter state at t (after this sample)
    Covariance P;
  };
  PlatformParams platform_;
  EstimatorParams params_;
  std::vector<Sample> ring_;  // preallocated
  int head_ = 0, count_ = 0;  // head_: next write slot
  bool has_fix_ = false;
  double fix_t_ = 0.0;        // capture time of the newest used fix
  State fix_s_;               // filter state just after that fix (replay never starts earlier)
  Covariance fix_P_;
  State s_;                   // current state at cur_t_ = max(fix capture, newest wheel sample)
  Covariance P_;
  double cur_t_ = 0.0;
  double last_wheel_t_ = -1.0;
  WheelSpeeds last_w_ = WheelSpeeds::Zero();
  ModelSlip slip_out_;
  long fixes_older_than_history_ = 0, fixes_used_ = 0, fixes_rejected_ = 0, gate_resets_ = 0;
  int rejected_in_row_ = 0;
  long longest_gated_run_ = 0;
  double longest_gated_run_s_ = 0.0;
  double last_chi2_ = 0.0;
  Covariance P0_;             // initial covariance (slip prior; the pose part set at the first fix)
  Eigen::Matrix3d R_;         // fix measurement covariance in use
  Eigen::Vector2d R_floor_;   // configured position and heading variance
  Eigen::Vector3d bias_var_;  // stationary variance of the fix bias (x, y, heading)
  Eigen::Vector3d bias_rate_; // 1 / its time constants
  Eigen::Vector2d noise_mean_;  // running mean of the noise samples (FixNoiseLearning)
  bool has_prev_fix_ = false;   // the previous fix (used or not) for FixNoiseLearning:
  double prev_fix_t_ = 0.0;     // its capture time,
  Pose prev_fix_z_;             // the fix (heading unwrapped)
  Pose prev_fix_state_;         // and the filter's pose at that time (after its update, if used)

  Sample& at(int k);  // k = 0: oldest
  const Sample& at(int k) const;
  // Index of the newest sample with t <= t_s (-1: none).
  int newest_at_or_before(double t_s) const;
  // Mean (and covariance if P) moved by wheel speeds w held over dt_s.
  void predict(State* s, Covariance* P, const WheelSpeeds& w, double dt_s) const;
  // Mean and covariance from (s, P) at from_s to to_s through the recorded samples.
  void propagate(State* s, Covariance* P, double from_s, double to_s) const;
  // The pose restarts at the fix, the bias at its prior (zero), uncorrelated with the slip.
  void init_at_fix(const Pose& fix);
  // z: this fix (unwrapped) captured at tc, x: the filter's pose predicted to tc.
  void learn_fix_noise(double tc, const Pose& z, const Pose& x);
  void remember_fix(double tc, const Pose& z, const Pose& x);
  void bound_slip(State* s, Covariance* P) const;
  void update_slip_output(double dt_s);
};

}  // namespace skid
