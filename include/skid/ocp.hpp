// The optimal control problem of the reference paper (README.md) and its multiple-shooting NLP
// transcription.
#pragma once
#include <limits>
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/types.hpp"

namespace skid {

// |u|_R (the paper: makes the platform lag the reference) or |u - u_ref|_R (deviation from the
// reference's feed-forward wheel speeds; the default: no lag, and with q_rate it keeps the VSLAM
// noise of the estimate out of the commanded speed: docs/velocity.md).
enum class EffortTerm { kAbsolute, kDeviation };

// Which way the wheels may turn (YAML drive.direction; docs/drive_direction.md).
// kForwardOnly (the paper): u_min <= u <= u_max with u_min > 0, away from the dead zone; the
// platform cannot turn in place or back up. kBidirectional: -u_max <= u <= u_max, through the
// dead zone (the model's smooth step g(u) is odd in u, so the same model holds both ways):
// it can counter-rotate its wheels to align and back up where the reference does; u_min is
// then not a bound.
enum class DriveDirection { kForwardOnly, kBidirectional };

struct OcpParams {
  int horizon = 30;                      // N
  double stage_dt_s = 0.1;               // dt
  Integrator integrator = Integrator::kEuler;
  Vec3 q_pose = Vec3(20.0, 20.0, 12.0);  // Qx (diagonal)
  Vec3 q_rate = Vec3(20.0, 20.0, 2.0);   // Qxd (not given in the paper: assumption; docs/velocity.md)
  Vec2 r_effort = Vec2(0.2, 0.2);        // R
  Vec3 q_pose_terminal = Vec3(20.0, 20.0, 12.0);  // QxN
  Vec3 q_rate_terminal = Vec3(20.0, 20.0, 2.0);   // QxdN (assumption, as q_rate)
  EffortTerm effort = EffortTerm::kDeviation;  // the paper: kAbsolute
  Vec2 u_min = Vec2(0.1, 0.1);           // [rad/s], positive: forward only, away from dead zone
  Vec2 u_max = Vec2(0.8, 0.8);           // [rad/s]
  DriveDirection direction = DriveDirection::kForwardOnly;  // read from drive.direction
  // Bidirectional: at each start the trajectory clock waits until the heading error is within
  // this (drive.align_heading_rad; StartAlignment, include/skid/start_alignment.hpp).
  double align_heading_rad = 0.1;
  Vec2 du_min = Vec2(-0.2, -0.2);        // [rad/s^2]
  Vec2 du_max = Vec2(0.2, 0.2);          // [rad/s^2]
  Vec3 x_min = Vec3::Constant(-std::numeric_limits<double>::infinity());
  Vec3 x_max = Vec3::Constant(std::numeric_limits<double>::infinity());

  bool IsValid(std::string* error) const;
  // The wheel-speed lower bound every part uses (OCP bounds, controller and daemon clamps,
  // feasibility): u_min forward only, -u_max bidirectional.
  Vec2 u_lower() const { return direction == DriveDirection::kBidirectional ? Vec2(-u_max) : u_min; }
  // A stage's lower wheel bound from the reference window's floor (ReferenceWindow::u_lo,
  // skid/wheel_floor.hpp): kept within [min(0, u_lower), u_lower]; a non-finite floor is u_lower.
  Vec2 stage_lower(const Vec2& floor) const {
    const Vec2 lo = u_lower();
    return floor.allFinite() ? Vec2(floor.cwiseMax(lo.cwiseMin(0.0)).cwiseMin(lo)) : lo;
  }
  // The sent stream's rate bound (docs/safety.md, "Rate limit"): u moved at most dt_s * du from
  // the previous command `from`. The NLP bounds u_1 against the measured u_0 over one stage only,
  // which re-anchored every control period lets the stream run faster than du.
  Vec2 rate_limited(const Vec2& u, const Vec2& from, double dt_s) const {
    return u.cwiseMax(from + dt_s * du_min).cwiseMin(from + dt_s * du_max);
  }
  // Residual weights of the cost (cost = 1/2 |r|^2, so sqrt of the diagonal weights), the same
  // for every backend: stage k < N; terminal |r_N|^2 = 1/2 |sqrt(2) r_N|^2 with no effort term.
  ResidualWeights stage_weights() const;
  ResidualWeights terminal_weights() const;

  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  // direction and align_heading_rad are not among them: they are the section "drive" (Drive).
  template <typename F>
  void for_each_field(F&& f) {
    f("horizon", &horizon);
    f("stage_dt_s", &stage_dt_s);
    f("integrator", &integrator);
    f("q_pose", &q_pose);
    f("q_rate", &q_rate);
    f("r_effort", &r_effort);
    f("q_pose_terminal", &q_pose_terminal);
    f("q_rate_terminal", &q_rate_terminal);
    f("effort", &effort);
    f("u_min", &u_min);
    f("u_max", &u_max);
    f("du_min", &du_min);
    f("du_max", &du_max);
    f("x_min", &x_min);
    f("x_max", &x_max);
  }
  // The YAML section "drive": the fields of the OCP that the drive's direction sets.
  struct Drive {
    OcpParams* ocp;
    template <typename F>
    void for_each_field(F&& f) {
      f("direction", &ocp->direction);
      f("align_heading_rad", &ocp->align_heading_rad);
    }
  };
};

// The reference over the horizon, stage k = 0..N at t + k dt.
struct ReferenceWindow {
  std::vector<Pose> pose;         // N + 1
  std::vector<Vec3> rate;         // N + 1
  std::vector<WheelSpeeds> u_ff;  // N + 1, feed-forward wheel speeds
  // N + 1, the lower wheel bound of stage k (WheelFloor: u_lower, released where the reference
  // comes to rest); NaN (resize's default) is u_lower (OcpParams::stage_lower).
  std::vector<WheelSpeeds> u_lo;
  void resize(int horizon);
};

// Everything one solve needs besides the warm start.
struct OcpInput {
  Pose x0 = Pose::Zero();           // measured pose (alpha unwrapped near the reference)
  WheelSpeeds u0 = WheelSpeeds::Zero();  // measured wheel speeds, projected onto [u_min, u_max]
  ReferenceWindow ref;
  ModelSlip slip;  // run-time slip of the model for this solve (both backends set it)
};

// Primal plan: x_0..x_N and u_0..u_{N-1}.
struct Plan {
  std::vector<Pose> x;
  std::vector<WheelSpeeds> u;
  void resize(int horizon);
  bool all_finite() const;
  // Move the plan forward by shift_s seconds (0 < shift_s, usually << dt): every stage is
  // linearly interpolated at t_k + shift_s; the tail extrapolates the last stage linearly (x and
  // u: an active acceleration bound at the end stays active). No allocation.
  void shift(double shift_s, double stage_dt_s);
};

// Multiple-shooting transcription, z = [x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N]
// (size 5N + 3). Constraints, in this order:
//   x_0 - x0_msr = 0 (3), u_0 - u0_msr = 0 (2),
//   x_{k+1} - F(x_k, u_k) = 0, k = 0..N-1 (3N),
//   du_min <= (u_{k+1} - u_k) / dt <= du_max, k = 0..N-2 (2(N-1), linear).
// Variable bounds: x_min <= x_k <= x_max, u_lower() <= u_k <= u_max for k >= 1 (x_0 and u_0 are
// pinned by their equalities and carry no bounds: a bound active together with the equality,
// e.g. u0 projected onto u_min at rest, would make the constraint Jacobian rank-deficient).
// Cost: 1/2 sum_{k=1}^{N-1} |r_k|^2 + |r_N|^2 with r_N the terminal residual (pose and rate,
// the rate evaluated as f(x_N, u_{N-1})), as in the paper (J = 1/2 sum L_k + L_N).
// All memory is sized at construction.
class MultipleShootingNlp {
 public:
  MultipleShootingNlp(const Model& model, const OcpParams& params);

  int horizon() const { return n_; }
  int num_variables() const { return 5 * n_ + 3; }
  int num_constraints() const { return 5 + 3 * n_ + 2 * (n_ - 1); }
  static int x_index(int k) { return 5 * k; }
  static int u_index(int k) { return 5 * k + 3; }
  static constexpr int kStageStride = 5;  // x_index(k + 1) - x_index(k)
  // First row of the dynamics x_{k+1} - F(x_k, u_k) and of the rate rows of stage k.
  static int dynamics_row(int k) { return 5 + 3 * k; }
  int rate_row(int k) const { return 5 + 3 * n_ + 2 * k; }

  const OcpParams& params() const { return params_; }
  const Model& model() const { return model_; }

  void set_input(const OcpInput& in);  // copies (no allocation once sized)
  const OcpInput& input() const { return in_; }

  void bounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const;
  double cost(const double* z) const;
  void cost_gradient(const double* z, double* grad) const;
  void constraints(const double* z, double* g) const;

  int jacobian_nnz() const;
  void jacobian_structure(int* rows, int* cols) const;
  void jacobian_values(const double* z, double* values) const;

  // Lower triangle of the Lagrangian Hessian, fixed block structure (5x5 stage blocks).
  enum class HessianKind { kExact, kGaussNewton };
  int hessian_nnz() const;
  void hessian_structure(int* rows, int* cols) const;
  void hessian_values(HessianKind kind, const double* z, double obj_factor, const double* lambda,
                      double* values) const;

  void plan_to_z(const Plan& plan, double* z) const;
  void z_to_plan(const double* z, Plan* plan) const;

 private:
  Model model_;  // by value: a temporary passed to make_solver must not dangle
  OcpParams params_;
  int n_;
  OcpInput in_;
  ResidualWeights w_stage_, w_terminal_;
};

}  // namespace skid
