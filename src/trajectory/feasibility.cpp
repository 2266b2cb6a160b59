// The reference's feed-forward wheel speeds and accelerations against the OCP's bounds.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "skid/feasibility.hpp"

namespace skid {
namespace {

// Excursions of one wheel past one bound closer than this are one stretch in the report.
constexpr double kMergeGapS = 1.0;
const char* bound_text(FeasibilityBound b) {
  switch (b) {
    case FeasibilityBound::kSpeedMin: return "speed below u_min";  // -u_max bidirectional
    case FeasibilityBound::kSpeedMax: return "speed above u_max";
    case FeasibilityBound::kAccelMin: return "acceleration below du_min";
    case FeasibilityBound::kAccelMax: return "acceleration above du_max";
  }
  return "?";
}

bool is_speed(FeasibilityBound b) {
  return b == FeasibilityBound::kSpeedMin || b == FeasibilityBound::kSpeedMax;
}

// Below this the reference holds its speed (the paper's ramps accelerate at ~0.03-0.05 m/s^2).
constexpr double kSteadyAccelMps2 = 0.01;
// Bidirectional: below this mean wheel speed the reference is at rest (half the paper's u_min).
constexpr double kAtRestRadS = 0.05;

}  // namespace

bool reference_moving(const WheelSpeeds& u, const OcpParams& ocp) {
  return ocp.direction == DriveDirection::kForwardOnly ? u.mean() >= 0.5 * ocp.u_min.minCoeff()
                                                       : std::abs(u.mean()) >= kAtRestRadS;
}

bool lower_speed_bound_counts(const WheelSpeeds& u, double accel_mps2, const OcpParams& ocp) {
  if (ocp.direction != DriveDirection::kForwardOnly) return true;
  const double lo = u.minCoeff(), hi = u.maxCoeff();
  const bool too_tight =
      reference_moving(u, ocp) && lo / hi < ocp.u_min.minCoeff() / ocp.u_max.maxCoeff();
  const bool steady = u.mean() >= ocp.u_min.minCoeff() && accel_mps2 <= kSteadyAccelMps2;
  const bool reversing = u.mean() <= -0.5 * ocp.u_min.minCoeff();
  return too_tight || steady || reversing;
}

FeasibilityReport check_feasibility(const Trajectory& trajectory, const Model& model,
                                    const OcpParams& ocp, double step_s) {
  FeasibilityReport report;
  report.step_s = step_s;
  const double duration = trajectory.duration_s();
  const int n = std::max(1, static_cast<int>(std::ceil(duration / step_s)));
  auto wheels = [&](double t) {
    const ReferenceSample s = trajectory.sample(t);
    return model.wheel_speeds(s.speed_mps, s.yaw_rate_radps);
  };
  // The last stretch per (wheel, bound), -1 when none.
  int open[2][4] = {{-1, -1, -1, -1}, {-1, -1, -1, -1}};
  auto visit = [&](double t, int wheel, FeasibilityBound b, double value, double limit,
                   bool outside) {
    if (!outside) return;
    int& o = open[wheel][static_cast<int>(b)];
    // One stretch per turn: the spline rings around a curvature step, so the excursions come and
    // go within a fraction of a second.
    if (o < 0 || t - report.violations[static_cast<size_t>(o)].t_end_s > kMergeGapS) {
      FeasibilityViolation v;
      v.t_begin_s = v.t_end_s = v.worst_t_s = t;
      v.wheel = wheel;
      v.bound = b;
      v.worst = value;
      v.limit = limit;
      o = static_cast<int>(report.violations.size());
      report.violations.push_back(v);
    }
    FeasibilityViolation& v = report.violations[static_cast<size_t>(o)];
    v.t_end_s = t;
    if (std::abs(value - limit) > v.excess()) {
      v.worst = value;
      v.worst_t_s = t;
    }
  };
  for (int i = 0; i <= n; ++i) {
    const double t = std::min(i * step_s, duration);
    const WheelSpeeds u = wheels(t);
    const WheelSpeeds du = (wheels(t + 0.5 * step_s) - wheels(t - 0.5 * step_s)) / step_s;
    // The rules: reference_moving, lower_speed_bound_counts (skid/feasibility.hpp).
    const Vec2 u_lo = ocp.u_lower();
    const bool moving = reference_moving(u, ocp);
    const double accel_mps2 =
        std::abs(trajectory.sample(t + 0.5 * step_s).speed_mps -
                 trajectory.sample(t - 0.5 * step_s).speed_mps) / step_s;
    const bool lower_counts = lower_speed_bound_counts(u, accel_mps2, ocp);
    for (int w = 0; w < 2; ++w) {
      visit(t, w, FeasibilityBound::kSpeedMin, u[w], u_lo[w],
            lower_counts && u[w] < u_lo[w]);
      visit(t, w, FeasibilityBound::kSpeedMax, u[w], ocp.u_max[w], u[w] > ocp.u_max[w]);
      visit(t, w, FeasibilityBound::kAccelMin, du[w], ocp.du_min[w],
            moving && du[w] < ocp.du_min[w]);
      visit(t, w, FeasibilityBound::kAccelMax, du[w], ocp.du_max[w],
            moving && du[w] > ocp.du_max[w]);
    }
  }
  std::stable_sort(report.violations.begin(), report.violations.end(),
                   [](const FeasibilityViolation& a, const FeasibilityViolation& b) {
                     return a.t_begin_s < b.t_begin_s;
                   });
  for (const FeasibilityViolation& v : report.violations) {
    double& m = is_speed(v.bound) ? report.max_speed_excess_rad_s : report.max_accel_excess_rad_s2;
    m = std::max(m, v.excess());
  }
  // The union of the stretches (sorted by their beginnings) over the duration.
  double covered = 0.0, open_begin = 0.0, open_end = -1.0;
  for (const FeasibilityViolation& v : report.violations) {
    if (v.t_begin_s > open_end) {
      if (open_end >= open_begin) covered += open_end - open_begin + step_s;
      open_begin = v.t_begin_s;
      open_end = v.t_end_s;
    } else {
      open_end = std::max(open_end, v.t_end_s);
    }
  }
  if (open_end >= open_begin) covered += open_end - open_begin + step_s;
  report.outside_share = duration > 0.0 ? std::min(1.0, covered / duration) : 0.0;
  return report;
}

bool check_reference(const Trajectory& trajectory, const PlatformParams& platform,
                     const OcpParams& ocp, FeasibilityPolicy policy, FeasibilityReport* report,
                     std::string* error) {
  *report = check_feasibility(trajectory, Model(platform), ocp);
  if (report->feasible() || policy != FeasibilityPolicy::kReject) return true;
  if (error) {
    std::string first = feasibility_text(FeasibilityReport{report->step_s, {report->violations[0]}});
    first.pop_back();  // the newline
    *error = "trajectory.feasibility: reject: '" + trajectory.name() +
             "' leaves the wheel bounds: " + first;
    if (report->violations.size() > 1)
      *error += " (and " + std::to_string(report->violations.size() - 1) + " more)";
  }
  return false;
}

std::string feasibility_text(const FeasibilityReport& report) {
  if (report.feasible()) return "feasible within the wheel bounds\n";
  std::string out;
  char line[256];
  for (const FeasibilityViolation& v : report.violations) {
    const char* unit = is_speed(v.bound) ? "rad/s" : "rad/s^2";
    std::snprintf(line, sizeof line, "t %.2f-%.2f s: %s wheel %s: %.3g %s against %.3g (by %.3g) at %.2f s\n",
                  v.t_begin_s, v.t_end_s, v.wheel == 0 ? "right" : "left", bound_text(v.bound),
                  v.worst, unit, v.limit, v.excess(), v.worst_t_s);
    out += line;
  }
  return out;
}

}  // namespace skid
