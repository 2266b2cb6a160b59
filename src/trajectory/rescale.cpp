// trajectory.feasibility: rescale (docs/rescale.md). The path parameter is the original
// trajectory's time s; the new schedule is s(t) with x(s) = (ds/dt)^2 on a uniform grid in s,
// piecewise constant d2s/dt2 between nodes (x linear in s). Wheel speeds scale with ds/dt, their
// rates are d2s/dt2 u(s) + (ds/dt)^2 u'(s) (u' = du/ds, the original's wheel accelerations).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <limits>
#include <vector>

#include "skid/feasibility.hpp"
#include "skid/rescale.hpp"

namespace skid {
namespace {

constexpr double kGridS = 0.01;     // largest grid step in original time (T / K exactly)
constexpr double kMargin = 0.9;     // share of each bound the new schedule may use
constexpr double kMinX = 1e-4;      // (ds/dt)^2 floor: never slower than 1 % of the original
constexpr double kSlowedRatio = 0.999;  // below this ds/dt a node counts as slowed

struct Node {
  Vec2 u = Vec2::Zero(), du = Vec2::Zero();  // wheel speeds and du/ds of the original at s
  double x_max = 1.0;                        // from the speed bounds (and 1: never faster)
  bool moving = false;
};

// The interval [lo, hi] of d2s/dt2 that keeps both wheels' rates in the bounds at x; false if
// empty.
bool accel_interval(const Node& n, double x, const Vec2& du_min, const Vec2& du_max, double* lo,
                    double* hi) {
  *lo = -std::numeric_limits<double>::infinity();
  *hi = std::numeric_limits<double>::infinity();
  if (!n.moving) return true;
  for (int i = 0; i < 2; ++i) {
    const double a = n.u[i], b = x * n.du[i];
    if (std::abs(a) < 1e-9) {
      if (b < du_min[i] || b > du_max[i]) return false;
      continue;
    }
    double l = (du_min[i] - b) / a, h = (du_max[i] - b) / a;
    if (a < 0.0) std::swap(l, h);
    *lo = std::max(*lo, l);
    *hi = std::min(*hi, h);
  }
  return *lo <= *hi;
}

// The largest x in [0, x_hi] with pred(x) true, pred monotone (true at 0); bisection.
template <typename P>
double largest(double x_hi, P pred) {
  if (pred(x_hi)) return x_hi;
  double a = 0.0, b = x_hi;
  for (int it = 0; it < 50; ++it) {
    const double m = 0.5 * (a + b);
    (pred(m) ? a : b) = m;
  }
  return a;
}

class RescaledTrajectory : public Trajectory {
 public:
  RescaledTrajectory(std::unique_ptr<Trajectory> original, double h, std::vector<double> sd,
                     std::vector<double> tau)
      : original_(std::move(original)), h_(h), sd_(std::move(sd)), tau_(std::move(tau)) {}

  ReferenceSample sample(double t_s) const override {
    if (!(t_s > 0.0)) return original_->sample(t_s);
    if (t_s >= tau_.back()) return original_->sample(original_->duration_s() + 1.0);  // at rest
    // The grid interval holding t_s: tau_ increases strictly.
    const auto it = std::upper_bound(tau_.begin(), tau_.end(), t_s);
    const std::size_t k = static_cast<std::size_t>(it - tau_.begin()) - 1;
    const double dt = t_s - tau_[k];
    const double sdd = (sd_[k + 1] * sd_[k + 1] - sd_[k] * sd_[k]) / (2.0 * h_);
    const double s = std::min(k * h_ + sd_[k] * dt + 0.5 * sdd * dt * dt,
                              original_->duration_s());
    const double sd = std::max(0.0, sd_[k] + sdd * dt);
    ReferenceSample r = original_->sample(s);
    r.rate *= sd;
    r.speed_mps *= sd;
    r.yaw_rate_radps *= sd;
    return r;
  }
  double duration_s() const override { return tau_.back(); }
  const std::string& name() const override { return original_->name(); }

 private:
  std::unique_ptr<Trajectory> original_;
  double h_;                 // grid step in original time
  std::vector<double> sd_;   // ds/dt at s_k = k h_
  std::vector<double> tau_;  // new time at s_k
};

}  // namespace

std::unique_ptr<Trajectory> rescale_trajectory(std::unique_ptr<Trajectory> original,
                                               const Model& model, const OcpParams& ocp,
                                               RescaleReport* report) {
  *report = RescaleReport{};
  const double T = original->duration_s();
  const int K = std::max(1, static_cast<int>(std::ceil(T / kGridS)));
  const double h = T > 0.0 ? T / K : kGridS;  // the last node at the end
  const Vec2 u_lo = kMargin * ocp.u_lower(), u_hi = kMargin * ocp.u_max;
  const Vec2 du_lo = kMargin * ocp.du_min, du_hi = kMargin * ocp.du_max;
  const bool forward_only = ocp.direction == DriveDirection::kForwardOnly;
  auto wheels = [&](double s) {
    const ReferenceSample r = original->sample(s);
    return model.wheel_speeds(r.speed_mps, r.yaw_rate_radps);
  };
  std::vector<Node> nodes(static_cast<std::size_t>(K) + 1);
  for (int k = 0; k <= K; ++k) {
    Node& n = nodes[static_cast<std::size_t>(k)];
    const double s = k * h;
    n.u = wheels(s);
    n.du = (wheels(s + 0.5 * h) - wheels(s - 0.5 * h)) / h;
    n.moving = reference_moving(n.u, ocp);  // accelerations count only while moving
    // Speed: ds/dt u_i within [u_lo, u_hi].
    // Forward only, u_min is no limit here (slowing lowers the inner wheel with the outer one:
    // it cannot be met by slowing; the check of the result reports it).
    double sd_max = 1.0;
    for (int i = 0; i < 2; ++i) {
      if (n.u[i] > 0.0 && u_hi[i] > 0.0) sd_max = std::min(sd_max, u_hi[i] / n.u[i]);
      if (!forward_only && n.u[i] < 0.0 && u_lo[i] < 0.0)
        sd_max = std::min(sd_max, u_lo[i] / n.u[i]);
    }
    n.x_max = std::max(kMinX, sd_max * sd_max);
    // Acceleration: some d2s/dt2 must exist at x (the "second-order" limit).
    n.x_max = std::max(kMinX, largest(n.x_max, [&](double x) {
                         double lo, hi;
                         return accel_interval(n, x, du_lo, du_hi, &lo, &hi);
                       }));
  }
  std::vector<double> x(static_cast<std::size_t>(K) + 1);
  for (int k = 0; k <= K; ++k) x[static_cast<std::size_t>(k)] = nodes[static_cast<std::size_t>(k)].x_max;
  // The interval's d2s/dt2 = (x_{k+1} - x_k) / 2h acts at both of its nodes: checked at each.
  // Backward: from x_k, braking at most as hard as allowed (at k and at k + 1) reaches x_{k+1}.
  for (int k = K - 1; k >= 0; --k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const double next = x[i + 1];
    double lo1, hi1;
    if (!accel_interval(nodes[i + 1], next, du_lo, du_hi, &lo1, &hi1)) lo1 = 0.0;
    x[i] = std::max(kMinX, largest(x[i], [&](double xk) {
      double lo, hi;
      if (!accel_interval(nodes[i], xk, du_lo, du_hi, &lo, &hi)) return false;
      const double sdd = (next - xk) / (2.0 * h);
      return sdd >= lo && sdd >= lo1;
    }));
  }
  // Forward: from x_k, speeding up at most as hard as allowed (at k and at k + 1).
  for (int k = 0; k < K; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const double xk = x[i];
    double lo, hi;
    if (!accel_interval(nodes[i], xk, du_lo, du_hi, &lo, &hi)) continue;
    x[i + 1] = std::max(kMinX, largest(x[i + 1], [&](double xn) {
      double lo1, hi1;
      if (!accel_interval(nodes[i + 1], xn, du_lo, du_hi, &lo1, &hi1)) return false;
      const double sdd = (xn - xk) / (2.0 * h);
      return sdd <= hi && sdd <= hi1;
    }));
  }

  std::vector<double> sd(x.size()), tau(x.size());
  for (std::size_t k = 0; k < x.size(); ++k) sd[k] = std::sqrt(x[k]);
  tau[0] = 0.0;
  for (std::size_t k = 1; k < x.size(); ++k) tau[k] = tau[k - 1] + 2.0 * h / (sd[k - 1] + sd[k]);
  // The report: maximal runs of slowed nodes.
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (sd[k] >= kSlowedRatio) continue;
    std::size_t e = k;
    while (e + 1 < x.size() && sd[e + 1] < kSlowedRatio) ++e;
    RescaleStretch st;
    st.t_begin_s = k * h;
    st.t_end_s = e * h;
    st.new_begin_s = tau[k];
    st.new_end_s = tau[e];
    for (std::size_t j = k; j <= e; ++j)
      if (sd[j] < st.min_ratio) {
        st.min_ratio = sd[j];
        st.min_ratio_t_s = j * h;
      }
    report->stretches.push_back(st);
    k = e;
  }
  report->added_s = tau.back() - T;
  return std::make_unique<RescaledTrajectory>(std::move(original), h, std::move(sd),
                                              std::move(tau));
}

std::string rescale_text(const RescaleReport& report) {
  if (!report.rescaled()) return "not slowed\n";
  std::string out;
  char line[256];
  for (const RescaleStretch& s : report.stretches) {
    std::snprintf(line, sizeof line,
                  "t %.2f-%.2f s (now %.2f-%.2f s): slowed to %.0f %% at %.2f s, +%.2f s\n",
                  s.t_begin_s, s.t_end_s, s.new_begin_s, s.new_end_s, 100.0 * s.min_ratio,
                  s.min_ratio_t_s, s.added_s());
    out += line;
  }
  std::snprintf(line, sizeof line, "%zu stretch(es) slowed, +%.2f s in all\n",
                report.stretches.size(), report.added_s);
  return out + line;
}

}  // namespace skid
