// Multiple-shooting transcription of the tracking OCP (the reference paper's, README.md).
#include "skid/ocp.hpp"

#include <algorithm>
#include <cmath>
#include "skid/check.hpp"

namespace skid {

namespace {

// Lower-triangle position (i >= j) inside a packed 5x5 block: 15 entries, row-major.
inline int tri(int i, int j) { return i * (i + 1) / 2 + j; }

ResidualWeights sqrt_weights(const Vec3& qp, const Vec3& qr, const Vec2& re, double scale) {
  ResidualWeights w;
  w.pose = (scale * qp).cwiseSqrt();
  w.rate = (scale * qr).cwiseSqrt();
  w.effort = (scale * re).cwiseSqrt();
  return w;
}
}  // namespace

ResidualWeights OcpParams::stage_weights() const {
  return sqrt_weights(q_pose, q_rate, r_effort, 1.0);
}
ResidualWeights OcpParams::terminal_weights() const {
  return sqrt_weights(q_pose_terminal, q_rate_terminal, Vec2::Zero(), 2.0);
}

bool OcpParams::IsValid(std::string* error) const {
  Check c("ocp", error);
  c.int_range("horizon", horizon, 2, 10000);
  c.positive("stage_dt_s", stage_dt_s);
  c.each_non_negative("q_pose", q_pose);
  c.each_non_negative("q_rate", q_rate);
  c.each_non_negative("r_effort", r_effort);
  c.each_non_negative("q_pose_terminal", q_pose_terminal);
  c.each_non_negative("q_rate_terminal", q_rate_terminal);
  for (int i = 0; i < 2; ++i) {
    const std::string u_min_i = Check::indexed("u_min", i);
    c.finite(u_min_i, u_min[i]);
    c.finite(Check::indexed("u_max", i), u_max[i]);
    c.require(Check::indexed("u_max", i), u_max[i] > u_min[i],
              "> " + u_min_i + " (" + number_text(u_min[i]) + ")", u_max[i]);
    c.require(Check::indexed("du_min", i), std::isfinite(du_min[i]) && du_min[i] < 0.0,
              "finite and < 0", du_min[i]);
    c.positive(Check::indexed("du_max", i), du_max[i]);
    // Forward only means the wheels never turn backwards; both ways needs room on each side.
    if (direction == DriveDirection::kForwardOnly) {
      c.require(u_min_i, u_min[i] >= 0.0, ">= 0 with drive.direction forward_only", u_min[i]);
    } else {
      c.require(Check::indexed("u_max", i), u_max[i] > 0.0,
                "> 0 with drive.direction bidirectional", u_max[i]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    const std::string x_min_i = Check::indexed("x_min", i);
    c.require(Check::indexed("x_max", i), x_max[i] > x_min[i],  // false for NaN
              "> " + x_min_i + " (" + number_text(x_min[i]) + ")", x_max[i]);
  }
  return c.ok();
}

void ReferenceWindow::resize(int horizon) {
  pose.assign(horizon + 1, Pose::Zero());
  rate.assign(horizon + 1, Vec3::Zero());
  u_ff.assign(horizon + 1, WheelSpeeds::Zero());
  u_lo.assign(horizon + 1, WheelSpeeds::Constant(std::numeric_limits<double>::quiet_NaN()));
}

void Plan::resize(int horizon) {
  x.assign(horizon + 1, Pose::Zero());
  u.assign(horizon, WheelSpeeds::Zero());
}

bool Plan::all_finite() const {
  for (const auto& v : x)
    if (!v.allFinite()) return false;
  for (const auto& v : u)
    if (!v.allFinite()) return false;
  return true;
}

void Plan::shift(double shift_s, double stage_dt_s) {
  const int n = static_cast<int>(u.size());
  if (n < 1 || x.size() != u.size() + 1 || !(shift_s > 0.0) || !(stage_dt_s > 0.0)) return;
  const double q = shift_s / stage_dt_s;
  if (!std::isfinite(q)) return;
  // Tail: x continues linearly from its last stage (one Euler step at the last control, up to
  // the heading change); u continues linearly too, which keeps an active acceleration bound
  // active. Saved first because the in-place pass overwrites them.
  const Pose x_last = x[n], dx_last = x[n] - x[n - 1];
  const WheelSpeeds u_last = u[n - 1];
  const WheelSpeeds du_last = n >= 2 ? WheelSpeeds(u[n - 1] - u[n - 2]) : WheelSpeeds::Zero();
  auto x_at = [&](double s) -> Pose {  // s in stage units, old plan; reads indices >= floor(s)
    if (s >= n) return x_last + (s - n) * dx_last;
    const int i = static_cast<int>(s);
    const double f = s - i;
    return (1.0 - f) * x[i] + f * x[i + 1];
  };
  auto u_at = [&](double s) -> WheelSpeeds {
    if (s >= n - 1) return u_last + (s - (n - 1)) * du_last;
    const int i = static_cast<int>(s);
    const double f = s - i;
    return (1.0 - f) * u[i] + f * u[i + 1];
  };
  // Ascending: stage k reads old stages >= k only, which are not yet overwritten.
  for (int k = 0; k <= n; ++k) {
    const Pose xn = x_at(k + q);
    if (k < n) u[k] = u_at(k + q);
    x[k] = xn;
  }
}

MultipleShootingNlp::MultipleShootingNlp(const Model& model, const OcpParams& params)
    : model_(model), params_(params), n_(std::max(params.horizon, 2)) {
  params_.horizon = n_;
  in_.ref.resize(n_);
  w_stage_ = params_.stage_weights();
  w_terminal_ = params_.terminal_weights();  // J = 1/2 sum L_k + L_N
}

void MultipleShootingNlp::set_input(const OcpInput& in) {
  in_.x0 = in.x0;
  in_.u0 = in.u0;
  in_.slip = in.slip;
  model_.set_slip(in.slip);
  // A shorter window holds its last stage (a caller error, but never out of range).
  const ReferenceWindow& r = in.ref;
  if (r.pose.empty() || r.rate.empty() || r.u_ff.empty()) return;
  for (int k = 0; k <= n_; ++k) {
    in_.ref.pose[k] = r.pose[std::min<size_t>(k, r.pose.size() - 1)];
    in_.ref.rate[k] = r.rate[std::min<size_t>(k, r.rate.size() - 1)];
    in_.ref.u_ff[k] = r.u_ff[std::min<size_t>(k, r.u_ff.size() - 1)];
    in_.ref.u_lo[k] = r.u_lo.empty() ? WheelSpeeds::Constant(std::nan(""))
                                     : r.u_lo[std::min<size_t>(k, r.u_lo.size() - 1)];
  }
}

void MultipleShootingNlp::bounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const {
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= n_; ++k) {
    for (int i = 0; i < 3; ++i) {
      // x_0 is pinned by its equality: no bound, so a measurement outside stays feasible.
      z_lo[x_index(k) + i] = k == 0 ? -inf : params_.x_min[i];
      z_hi[x_index(k) + i] = k == 0 ? inf : params_.x_max[i];
    }
    if (k == n_) break;
    for (int i = 0; i < 2; ++i) {
      // u_0 likewise: a bound active together with the equality would break LICQ when the
      // measured speed sits on u_min (the platform at rest, projected).
      z_lo[u_index(k) + i] = k == 0 ? -inf : params_.stage_lower(in_.ref.u_lo[k])[i];
      z_hi[u_index(k) + i] = k == 0 ? inf : params_.u_max[i];
    }
  }
  const int neq = 5 + 3 * n_;
  for (int i = 0; i < neq; ++i) g_lo[i] = g_hi[i] = 0.0;
  for (int k = 0; k + 1 < n_; ++k)
    for (int i = 0; i < 2; ++i) {
      g_lo[neq + 2 * k + i] = params_.du_min[i];
      g_hi[neq + 2 * k + i] = params_.du_max[i];
    }
}

namespace {
inline Pose xk(const double* z, int k) { return Pose(z[5 * k], z[5 * k + 1], z[5 * k + 2]); }
inline WheelSpeeds uk(const double* z, int k) { return WheelSpeeds(z[5 * k + 3], z[5 * k + 4]); }
}  // namespace

double MultipleShootingNlp::cost(const double* z) const {
  const WheelSpeeds zero = WheelSpeeds::Zero();
  const bool dev = params_.effort == EffortTerm::kDeviation;
  Residual r;
  double c = 0.0;
  for (int k = 1; k < n_; ++k) {
    model_.residual(xk(z, k), uk(z, k), in_.ref.pose[k], in_.ref.rate[k],
                    dev ? in_.ref.u_ff[k] : zero, w_stage_, &r, nullptr);
    c += 0.5 * r.squaredNorm();
  }
  model_.residual(xk(z, n_), uk(z, n_ - 1), in_.ref.pose[n_], in_.ref.rate[n_], zero, w_terminal_,
                  &r, nullptr);
  c += 0.5 * r.squaredNorm();
  return c;
}

void MultipleShootingNlp::cost_gradient(const double* z, double* grad) const {
  const WheelSpeeds zero = WheelSpeeds::Zero();
  const bool dev = params_.effort == EffortTerm::kDeviation;
  std::fill(grad, grad + num_variables(), 0.0);
  Residual r;
  ResidualJac J;
  for (int k = 1; k < n_; ++k) {
    model_.residual(xk(z, k), uk(z, k), in_.ref.pose[k], in_.ref.rate[k],
                    dev ? in_.ref.u_ff[k] : zero, w_stage_, &r, &J);
    const Eigen::Matrix<double, 5, 1> g = J.transpose() * r;
    for (int i = 0; i < 5; ++i) grad[5 * k + i] += g[i];
  }
  model_.residual(xk(z, n_), uk(z, n_ - 1), in_.ref.pose[n_], in_.ref.rate[n_], zero, w_terminal_,
                  &r, &J);
  const Eigen::Matrix<double, 5, 1> g = J.transpose() * r;
  for (int i = 0; i < 3; ++i) grad[x_index(n_) + i] += g[i];
  for (int i = 0; i < 2; ++i) grad[u_index(n_ - 1) + i] += g[3 + i];
}

void MultipleShootingNlp::constraints(const double* z, double* g) const {
  for (int i = 0; i < 3; ++i) g[i] = z[i] - in_.x0[i];
  for (int i = 0; i < 2; ++i) g[3 + i] = z[3 + i] - in_.u0[i];
  for (int k = 0; k < n_; ++k) {
    const Pose xn = model_.step(params_.integrator, xk(z, k), uk(z, k), params_.stage_dt_s);
    for (int i = 0; i < 3; ++i) g[5 + 3 * k + i] = z[x_index(k + 1) + i] - xn[i];
  }
  const int neq = 5 + 3 * n_;
  const double inv_dt = 1.0 / params_.stage_dt_s;
  for (int k = 0; k + 1 < n_; ++k)
    for (int i = 0; i < 2; ++i)
      g[neq + 2 * k + i] = (z[u_index(k + 1) + i] - z[u_index(k) + i]) * inv_dt;
}

// Jacobian layout: [x0 rows: 3] [u0 rows: 2] then per stage k: 3 rows x (A: 3, B: 2, I: 1) = 18,
// then per rate row pair: 4.
int MultipleShootingNlp::jacobian_nnz() const { return 5 + 18 * n_ + 4 * (n_ - 1); }

void MultipleShootingNlp::jacobian_structure(int* rows, int* cols) const {
  int p = 0;
  for (int i = 0; i < 5; ++i) {
    rows[p] = i;
    cols[p++] = i;
  }
  for (int k = 0; k < n_; ++k)
    for (int i = 0; i < 3; ++i) {
      const int row = 5 + 3 * k + i;
      for (int j = 0; j < 5; ++j) {
        rows[p] = row;
        cols[p++] = 5 * k + j;
      }
      rows[p] = row;
      cols[p++] = x_index(k + 1) + i;
    }
  const int neq = 5 + 3 * n_;
  for (int k = 0; k + 1 < n_; ++k)
    for (int i = 0; i < 2; ++i) {
      rows[p] = neq + 2 * k + i;
      cols[p++] = u_index(k) + i;
      rows[p] = neq + 2 * k + i;
      cols[p++] = u_index(k + 1) + i;
    }
}

void MultipleShootingNlp::jacobian_values(const double* z, double* v) const {
  int p = 0;
  for (int i = 0; i < 5; ++i) v[p++] = 1.0;
  Pose xn;
  Mat33 A;
  Mat32 B;
  for (int k = 0; k < n_; ++k) {
    model_.step(params_.integrator, xk(z, k), uk(z, k), params_.stage_dt_s, &xn, &A, &B);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) v[p++] = -A(i, j);
      for (int j = 0; j < 2; ++j) v[p++] = -B(i, j);
      v[p++] = 1.0;
    }
  }
  const double inv_dt = 1.0 / params_.stage_dt_s;
  for (int k = 0; k + 1 < n_; ++k)
    for (int i = 0; i < 2; ++i) {
      v[p++] = -inv_dt;
      v[p++] = inv_dt;
    }
}

// Hessian layout: per stage k = 0..N-1 the lower triangle of the 5x5 block over [x_k; u_k]
// (15 entries), then the terminal block over [u_{N-1}; x_N] without the [u_{N-1}] 2x2 part
// that stage N-1 already holds: x_N x u_{N-1} (6) and x_N x x_N lower (6).
int MultipleShootingNlp::hessian_nnz() const { return 15 * n_ + 12; }

void MultipleShootingNlp::hessian_structure(int* rows, int* cols) const {
  int p = 0;
  for (int k = 0; k < n_; ++k)
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j <= i; ++j) {
        rows[p] = 5 * k + i;
        cols[p++] = 5 * k + j;
      }
  const int xn = x_index(n_), un = u_index(n_ - 1);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 2; ++j) {
      rows[p] = xn + i;
      cols[p++] = un + j;
    }
    for (int j = 0; j <= i; ++j) {
      rows[p] = xn + i;
      cols[p++] = xn + j;
    }
  }
}

void MultipleShootingNlp::hessian_values(HessianKind kind, const double* z, double obj_factor,
                                         const double* lambda, double* values) const {
  const WheelSpeeds zero = WheelSpeeds::Zero();
  const bool dev = params_.effort == EffortTerm::kDeviation;
  const bool exact = kind == HessianKind::kExact;
  std::fill(values, values + hessian_nnz(), 0.0);
  Residual r;
  ResidualJac J;
  Mat55 H;
  for (int k = 0; k < n_; ++k) {
    H.setZero();
    const Pose x = xk(z, k);
    const WheelSpeeds u = uk(z, k);
    if (k >= 1) {
      model_.residual(x, u, in_.ref.pose[k], in_.ref.rate[k], dev ? in_.ref.u_ff[k] : zero,
                      w_stage_, &r, &J);
      H.noalias() = obj_factor * (J.transpose() * J);
      if (exact) H += model_.residual_hessian(x, u, w_stage_, obj_factor * r);
    }
    // Continuity row x_{k+1} - F(x_k, u_k): its Hessian is -Hess(F).
    if (exact && lambda) {
      const Vec3 l(lambda[5 + 3 * k], lambda[6 + 3 * k], lambda[7 + 3 * k]);
      H -= model_.step_hessian(params_.integrator, x, u, params_.stage_dt_s, l);
    }
    double* b = values + 15 * k;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j <= i; ++j) b[tri(i, j)] = H(i, j);
  }
  // Terminal residual over [x_N; u_{N-1}] (Model's order), scattered into the layout above.
  const Pose x = xk(z, n_);
  const WheelSpeeds u = uk(z, n_ - 1);
  model_.residual(x, u, in_.ref.pose[n_], in_.ref.rate[n_], zero, w_terminal_, &r, &J);
  H.noalias() = obj_factor * (J.transpose() * J);
  if (exact) H += model_.residual_hessian(x, u, w_terminal_, obj_factor * r);
  double* b = values + 15 * (n_ - 1);  // u_{N-1} 2x2 lives in stage N-1 rows 3..4
  b[tri(3, 3)] += H(3, 3);
  b[tri(4, 3)] += H(4, 3);
  b[tri(4, 4)] += H(4, 4);
  double* t = values + 15 * n_;
  int p = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 2; ++j) t[p++] = H(i, 3 + j);
    for (int j = 0; j <= i; ++j) t[p++] = H(i, j);
  }
}

void MultipleShootingNlp::plan_to_z(const Plan& plan, double* z) const {
  for (int k = 0; k <= n_; ++k) {
    const Pose& x = plan.x[std::min<size_t>(k, plan.x.size() - 1)];
    for (int i = 0; i < 3; ++i) z[x_index(k) + i] = x[i];
    if (k == n_) break;
    const WheelSpeeds& u = plan.u[std::min<size_t>(k, plan.u.size() - 1)];
    for (int i = 0; i < 2; ++i) z[u_index(k) + i] = u[i];
  }
}

void MultipleShootingNlp::z_to_plan(const double* z, Plan* plan) const {
  if (static_cast<int>(plan->u.size()) != n_ || static_cast<int>(plan->x.size()) != n_ + 1)
    plan->resize(n_);
  for (int k = 0; k <= n_; ++k) {
    plan->x[k] = xk(z, k);
    if (k < n_) plan->u[k] = uk(z, k);
  }
}

}  // namespace skid
