// trajectory.rest_ends: creep (docs/rescale.md, "Starting and stopping forward only"). A
// forward-only platform cannot drive slower than the speed at which its slower wheel turns at
// u_min, so a reference that starts from rest on a smooth ramp runs behind the platform for the
// first seconds (and ahead of it at a ramp to rest at the end). The retimed reference leaves rest
// at 90 % of the wheel acceleration bound, holds the creep speed until the original schedule is
// as fast, then follows the original schedule, earlier by the time saved; the end mirrors it.
// Retiming happens in path length: the path (and the heading at rest) is the original's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "skid/creep.hpp"
#include "skid/feasibility.hpp"

namespace skid {
namespace {

constexpr double kGridS = 0.001;     // sampling step of the original in the end stretches [s]
constexpr double kInsideS = 1e-6;    // "just inside an end" [s]
constexpr double kAccelMargin = 0.9;  // share of the acceleration bound the retimed ends use
constexpr double kSpeedMargin = 1.05; // the creep speed's slower wheel at 105 % of u_min
// Curvature counts only once the original moves at this share of the straight creep speed
// (nearly at rest, the yaw rate from the direction of motion is ill-conditioned; the same
// threshold as check_feasibility's, half u_min).
constexpr double kCurvatureFromShare = 0.5;
// Speeds above -this are at rest, not reversing (a C2 spline overshoots a little where it
// leaves a standstill: -1e-6 m/s on a ramped start).
constexpr double kRestMps = 1e-4;

// One end of the original, sampled from its rest point towards the join point: original time,
// path length from the rest point, heading, curvature.
struct EndTable {
  std::vector<double> s, sigma, kappa;
  double creep_mps = 0.0, accel_mps2 = 0.0;
  double join_s = 0.0;      // original time of the join point
  double length_m = 0.0;    // path length from the rest point to the join point
  double duration_s = 0.0;  // retimed time from rest to the join point
};

// Creep speed and acceleration on a path of curvature kappa: the slower wheel at u_min, the
// faster wheel's acceleration within du_max (wheel speeds are linear in the speed at a given
// curvature). False where the turn is too tight for u_min at any speed.
bool creep_limits(const Model& model, const OcpParams& ocp, double kappa, double* v, double* a) {
  const WheelSpeeds per_mps = model.wheel_speeds(1.0, kappa);
  *v = 0.0;
  *a = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 2; ++i) {
    if (!(per_mps[i] > 0.0)) return false;
    *v = std::max(*v, kSpeedMargin * ocp.u_min[i] / per_mps[i]);
    *a = std::min(*a, kAccelMargin * std::min(ocp.du_max[i], -ocp.du_min[i]) / per_mps[i]);
  }
  return std::isfinite(*v) && *a > 0.0;
}

// Walks from the rest point at original time s0 in direction dir (+1 start, -1 end) until the
// original is at least as fast as the creep speed of the curvatures seen so far. False if the
// original does not start (end) at rest below creep speed, or never gets that fast, or turns
// too tightly for u_min before.
bool build_end(const Trajectory& original, const Model& model, const OcpParams& ocp, double s0,
               int dir, EndTable* e) {
  const double T = original.duration_s();
  double v_straight, a_straight;
  if (!creep_limits(model, ocp, 0.0, &v_straight, &a_straight)) return false;
  double vc = v_straight, ac = a_straight;
  double sigma = 0.0, last_v = 0.0, kappa = 0.0;
  const int n_max = static_cast<int>(std::ceil(T / kGridS));
  for (int k = 0; k <= n_max; ++k) {
    const double s = std::clamp(s0 + dir * k * kGridS, 0.0, T);
    const ReferenceSample r = original.sample(s);
    const double v = r.speed_mps;
    if (v < -kRestMps) return false;  // a reverse leg: not a forward-only end
    // Not at rest: nothing to retime. Tested just inside the end: the sample at the end itself
    // holds it at rest, also where the reference moves (prepared for a moving platform).
    if (k == 0 && original.sample(std::clamp(s0 + dir * kInsideS, 0.0, T)).speed_mps >= vc)
      return false;
    if (k > 0) sigma += 0.5 * (v + last_v) * kGridS;
    last_v = v;
    if (v >= kCurvatureFromShare * v_straight) {
      kappa = r.yaw_rate_radps / v;
      double vk, ak;
      if (!creep_limits(model, ocp, kappa, &vk, &ak)) return false;
      vc = std::max(vc, vk);
      ac = std::min(ac, ak);
    }
    e->s.push_back(s);
    e->sigma.push_back(sigma);
    e->kappa.push_back(kappa);
    if (v >= vc) {
      // The nearly-at-rest samples take the first well-conditioned curvature.
      for (double& kk : e->kappa) {
        if (kk != 0.0) break;
        kk = kappa;
      }
      e->creep_mps = vc;
      e->join_s = s;
      e->length_m = sigma;
      // Too short a stretch to reach creep speed at the bound: as steep as the original was.
      e->accel_mps2 = std::max(ac, vc * vc / (2.0 * std::max(sigma, 1e-9)));
      const double d_acc = vc * vc / (2.0 * e->accel_mps2);
      e->duration_s = vc / e->accel_mps2 + (sigma - d_acc) / vc;
      return true;
    }
    if (s == (dir > 0 ? T : 0.0)) return false;
  }
  return false;
}

// Path length from the rest point after retimed time tau, and the speed there.
void end_profile(const EndTable& e, double tau, double* sigma, double* v) {
  const double t_acc = e.creep_mps / e.accel_mps2;
  if (tau <= t_acc) {
    *v = e.accel_mps2 * tau;
    *sigma = 0.5 * e.accel_mps2 * tau * tau;
  } else {
    *v = e.creep_mps;
    *sigma = 0.5 * e.creep_mps * t_acc + e.creep_mps * (tau - t_acc);
  }
  *sigma = std::min(*sigma, e.length_m);
}

class CreepTrajectory : public Trajectory {
 public:
  CreepTrajectory(std::unique_ptr<Trajectory> original, bool has_start, EndTable start,
                  bool has_end, EndTable end)
      : original_(std::move(original)),
        has_start_(has_start), has_end_(has_end),
        start_(std::move(start)), end_(std::move(end)) {
    const double T = original_->duration_s();
    middle_begin_s_ = has_start_ ? start_.join_s : 0.0;
    middle_end_s_ = has_end_ ? end_.join_s : T;
    new_middle_begin_s_ = has_start_ ? start_.duration_s : 0.0;
    new_middle_end_s_ = new_middle_begin_s_ + (middle_end_s_ - middle_begin_s_);
    duration_s_ = new_middle_end_s_ + (has_end_ ? end_.duration_s : T - middle_end_s_);
  }

  ReferenceSample sample(double t_s) const override {
    if (!(t_s > 0.0)) return original_->sample(t_s);
    if (t_s >= duration_s_) return original_->sample(original_->duration_s() + 1.0);  // at rest
    if (t_s < new_middle_begin_s_) return end_sample(start_, t_s);
    if (t_s < new_middle_end_s_ || !has_end_)
      return original_->sample(middle_begin_s_ + (t_s - new_middle_begin_s_));
    return end_sample(end_, duration_s_ - t_s);
  }
  double duration_s() const override { return duration_s_; }
  const std::string& name() const override { return original_->name(); }

 private:
  // The original at the path length the retimed end has covered (from its rest point), moving
  // at the retimed speed along the original's heading and curvature.
  // Both ends move forward along the path; the end's table is walked backwards in time only.
  ReferenceSample end_sample(const EndTable& e, double tau) const {
    double sigma, v;
    end_profile(e, tau, &sigma, &v);
    const auto it = std::lower_bound(e.sigma.begin(), e.sigma.end(), sigma);
    std::size_t k = static_cast<std::size_t>(it - e.sigma.begin());
    k = std::clamp<std::size_t>(k, 1, e.sigma.size() - 1);
    const double span = e.sigma[k] - e.sigma[k - 1];
    const double f = span > 0.0 ? std::clamp((sigma - e.sigma[k - 1]) / span, 0.0, 1.0) : 1.0;
    const double s = e.s[k - 1] + f * (e.s[k] - e.s[k - 1]);
    const double kappa = e.kappa[k - 1] + f * (e.kappa[k] - e.kappa[k - 1]);
    ReferenceSample r = original_->sample(s);
    r.speed_mps = v;
    r.yaw_rate_radps = kappa * v;
    r.rate = Vec3(v * std::cos(r.pose(2)), v * std::sin(r.pose(2)), r.yaw_rate_radps);
    return r;
  }

  std::unique_ptr<Trajectory> original_;
  bool has_start_, has_end_;
  EndTable start_, end_;
  double middle_begin_s_ = 0.0, middle_end_s_ = 0.0;          // original times
  double new_middle_begin_s_ = 0.0, new_middle_end_s_ = 0.0;  // retimed
  double duration_s_ = 0.0;
};

}  // namespace

std::unique_ptr<Trajectory> creep_rest_ends(std::unique_ptr<Trajectory> original,
                                            const Model& model, const OcpParams& ocp,
                                            CreepReport* report) {
  *report = CreepReport{};
  if (ocp.direction != DriveDirection::kForwardOnly || !(ocp.u_min.minCoeff() > 0.0))
    return original;
  const double T = original->duration_s();
  EndTable start, end;
  const bool has_start = build_end(*original, model, ocp, 0.0, +1, &start);
  bool has_end = build_end(*original, model, ocp, T, -1, &end);
  // The two ends must not overlap (a path that never leaves creep speed's neighbourhood).
  if (has_start && has_end && end.join_s <= start.join_s) has_end = false;
  if (!has_start && !has_end) return original;
  if (has_start) {
    report->start = true;
    report->start_creep_mps = start.creep_mps;
    report->start_accel_mps2 = start.accel_mps2;
    report->start_join_s = start.join_s;
    report->start_new_join_s = start.duration_s;
  }
  if (has_end) {
    report->end = true;
    report->end_creep_mps = end.creep_mps;
    report->end_accel_mps2 = end.accel_mps2;
    report->end_join_s = end.join_s;
    report->end_length_s = end.duration_s;
    report->end_original_length_s = T - end.join_s;
  }
  auto result = std::make_unique<CreepTrajectory>(std::move(original), has_start, std::move(start),
                                                  has_end, std::move(end));
  report->saved_s = T - result->duration_s();
  return result;
}

std::string creep_text(const CreepReport& report) {
  if (!report.retimed()) return "ends not retimed\n";
  std::string out;
  char line[256];
  if (report.start) {
    std::snprintf(line, sizeof line,
                  "start: from rest at %.3f m/s^2 to %.3f m/s, on the schedule from %.2f s "
                  "(now %.2f s)\n",
                  report.start_accel_mps2, report.start_creep_mps, report.start_join_s,
                  report.start_new_join_s);
    out += line;
  }
  if (report.end) {
    std::snprintf(line, sizeof line,
                  "end: off the schedule at %.2f s, %.3f m/s then to rest at %.3f m/s^2 "
                  "(%.2f s instead of %.2f s)\n",
                  report.end_join_s, report.end_creep_mps, report.end_accel_mps2,
                  report.end_length_s, report.end_original_length_s);
    out += line;
  }
  std::snprintf(line, sizeof line, "%.2f s shorter in all\n", report.saved_s);
  return out + line;
}

}  // namespace skid
