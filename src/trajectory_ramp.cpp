// Ends that the platform can follow (docs/rescale.md, "Starting at speed"): a reference that
// starts faster than the platform is moving (a file cut from a longer run, a planner's output)
// begins with a ramp from the platform's speed at the wheel acceleration bound, the rest of its
// schedule later by what the ramp loses; one that ends moving comes to rest the same way. Only
// the schedule changes, through a time map tau(t) with tau' ramping linearly: the path, its
// heading and its curvature are the original's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "skid/feasibility.hpp"

namespace skid {
namespace {

constexpr double kAccelMargin = 0.9;  // share of the acceleration bound the ramps use (as creep)
constexpr double kMovingMps = 0.01;   // an end faster than this (beyond the platform's) is ramped
constexpr double kProbeS = 1e-6;      // samples just inside the ends: at 0 and at the end the
                                      // trajectories hold the pose at rest

// The original's wheel speeds per unit of tau' at original time t: the ramp's rate bound.
double ramp_rate_per_s(const Trajectory& original, const Model& model, const OcpParams& ocp,
                       double t) {
  const ReferenceSample r = original.sample(t);
  const WheelSpeeds u = model.wheel_speeds(r.speed_mps, r.yaw_rate_radps);
  double k = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 2; ++i) {
    const double du = kAccelMargin * std::min(ocp.du_max[i], -ocp.du_min[i]);
    if (std::abs(u(i)) > 0.0) k = std::min(k, du / std::abs(u(i)));
  }
  return k;
}

class RampedEnds final : public Trajectory {
 public:
  RampedEnds(std::unique_ptr<Trajectory> original, double r0, double k_start, double k_end)
      : original_(std::move(original)), r0_(r0), k_start_(k_start), k_end_(k_end) {
    const double T = original_->duration_s();
    start_s_ = k_start_ > 0.0 ? (1.0 - r0_) / k_start_ : 0.0;
    start_tau_ = r0_ * start_s_ + 0.5 * k_start_ * start_s_ * start_s_;
    end_s_ = k_end_ > 0.0 ? 1.0 / k_end_ : 0.0;
    end_tau_ = T - 0.5 * end_s_;  // original time where the end ramp begins
    end_begin_s_ = start_s_ + (end_tau_ - start_tau_);
    duration_s_ = end_begin_s_ + end_s_;
  }

  ReferenceSample sample(double t_s) const override {
    double tau, dtau;
    time_map(t_s, &tau, &dtau);
    ReferenceSample r = original_->sample(tau);
    r.rate *= dtau;
    r.speed_mps *= dtau;
    r.yaw_rate_radps *= dtau;
    return r;
  }
  double duration_s() const override { return duration_s_; }
  const std::string& name() const override { return original_->name(); }

  double start_ramp_s() const { return start_s_; }
  double end_ramp_s() const { return end_s_; }

 private:
  void time_map(double t, double* tau, double* dtau) const {
    if (!(t > 0.0)) {  // NaN holds the start too
      *tau = 0.0;
      *dtau = 0.0;
    } else if (t >= duration_s_) {
      *tau = original_->duration_s();
      *dtau = 0.0;
    } else if (t < start_s_) {
      *tau = r0_ * t + 0.5 * k_start_ * t * t;
      *dtau = r0_ + k_start_ * t;
    } else if (t < end_begin_s_ || end_s_ <= 0.0) {
      *tau = start_tau_ + (t - start_s_);
      *dtau = 1.0;
    } else {
      const double e = t - end_begin_s_;
      *tau = end_tau_ + e - 0.5 * k_end_ * e * e;
      *dtau = 1.0 - k_end_ * e;
    }
  }

  std::unique_ptr<Trajectory> original_;
  double r0_, k_start_, k_end_;
  double start_s_ = 0.0, start_tau_ = 0.0, end_s_ = 0.0, end_tau_ = 0.0, end_begin_s_ = 0.0;
  double duration_s_ = 0.0;
};

}  // namespace

std::unique_ptr<Trajectory> ramp_moving_ends(std::unique_ptr<Trajectory> original,
                                             const Model& model, const OcpParams& ocp,
                                             const PlatformStart& start, RampReport* report) {
  *report = RampReport{};
  const double T = original->duration_s();
  if (!(T > 2.0 * kProbeS)) return original;
  const double v0 = original->sample(kProbeS).speed_mps;
  const double v1 = original->sample(T - kProbeS).speed_mps;
  report->start_speed_mps = v0;
  report->from_speed_mps = start.speed_mps;
  report->end_speed_mps = v1;
  // The platform's speed as a share of the reference's (a platform moving the other way, or not
  // at all, starts the ramp from rest).
  const double r0 = std::abs(v0) > kMovingMps ? std::clamp(start.speed_mps / v0, 0.0, 1.0) : 1.0;
  const bool ramp_start = std::abs(v0) > kMovingMps && r0 < 1.0;
  const bool ramp_end = std::abs(v1) > kMovingMps;
  double k_start = ramp_start ? ramp_rate_per_s(*original, model, ocp, kProbeS) : 0.0;
  double k_end = ramp_end ? ramp_rate_per_s(*original, model, ocp, T - kProbeS) : 0.0;
  if (!std::isfinite(k_start)) k_start = 0.0;
  if (!std::isfinite(k_end)) k_end = 0.0;
  // Both ramps must fit in the original: the start's original time plus the end's.
  const double start_tau = k_start > 0.0 ? (1.0 - r0 * r0) / (2.0 * k_start) : 0.0;
  const double end_tau = k_end > 0.0 ? 0.5 / k_end : 0.0;
  if (start_tau + end_tau > T) {
    report->too_short = true;
    return original;
  }
  if (k_start <= 0.0 && k_end <= 0.0) return original;
  auto ramped = std::make_unique<RampedEnds>(std::move(original), r0, k_start, k_end);
  report->start = k_start > 0.0;
  report->end = k_end > 0.0;
  report->start_ramp_s = ramped->start_ramp_s();
  report->end_ramp_s = ramped->end_ramp_s();
  report->added_s = ramped->duration_s() - T;
  return ramped;
}

std::string ramp_text(const RampReport& r) {
  char line[200];
  std::string out;
  if (r.too_short) {
    std::snprintf(line, sizeof line,
                  "starts at %.3f m/s and ends at %.3f m/s, too short to ramp either end at the "
                  "wheel acceleration bound\n",
                  r.start_speed_mps, r.end_speed_mps);
    return line;
  }
  if (r.start) {
    std::snprintf(line, sizeof line,
                  "starts at %.3f m/s with the platform at %.3f m/s: ramped over %.2f s\n",
                  r.start_speed_mps, r.from_speed_mps, r.start_ramp_s);
    out += line;
  }
  if (r.end) {
    std::snprintf(line, sizeof line, "ends at %.3f m/s: ramped to rest over %.2f s\n",
                  r.end_speed_mps, r.end_ramp_s);
    out += line;
  }
  if (out.empty()) return "ends not ramped\n";
  std::snprintf(line, sizeof line, "+%.2f s in all\n", r.added_s);
  return out + line;
}

}  // namespace skid
