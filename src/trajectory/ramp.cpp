// Ends that the platform can follow (docs/references.md, "Ends"): a reference that
// starts faster than the platform is moving (a file cut from a longer run, a planner's output)
// begins with a ramp from the platform's speed at the wheel acceleration bound, the rest of its
// schedule later by what the ramp loses; one that ends moving comes to rest the same way. Only
// the schedule changes, through a time map tau(t) with tau' ramping linearly: the path, its
// heading and its curvature are the original's.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "skid/ramp.hpp"

namespace skid {
namespace {

constexpr double kAccelMargin = 0.9;  // share of the acceleration bound the ramps use (as creep)
constexpr double kMovingMps = 0.01;   // an end faster than this (beyond the platform's) is ramped
constexpr double kProbeS = 1e-6;      // samples just inside the ends: at 0 and at the end the
                                      // trajectories hold the pose at rest

// The original's standstill at an end: how long it stays within kStillM (and kStillRad) of its
// end pose, searched every kStillStepS from that end; 0 when shorter than kMinStillS (a smooth
// ramp from rest takes well under a second for its first millimetre: that is motion, not a wait).
constexpr double kStillM = 1e-3, kStillRad = 1e-3, kStillStepS = 0.01, kMinStillS = 1.0;
double still_s(const Trajectory& original, bool at_start) {
  const double T = original.duration_s();
  const Pose p0 = original.sample(at_start ? 0.0 : T).pose;
  double still = 0.0;
  for (double d = kStillStepS; d < T; d += kStillStepS) {
    const Pose p = original.sample(at_start ? d : T - d).pose;
    if (std::hypot(p(0) - p0(0), p(1) - p0(1)) > kStillM || std::abs(p(2) - p0(2)) > kStillRad)
      break;
    still = d;
  }
  return still >= kMinStillS ? still : 0.0;
}

// The original's times [lead, T - trail] on a new clock from 0: tau' ramps from r0 to 1 at
// k_start at the start and from 1 to 0 at k_end at the end (no ramp where k is 0).
class RampedEnds final : public Trajectory {
 public:
  RampedEnds(std::unique_ptr<Trajectory> original, double lead_s, double trail_s, double r0,
             double k_start, double k_end)
      : original_(std::move(original)), lead_s_(lead_s), r0_(r0), k_start_(k_start), k_end_(k_end) {
    const double T = original_->duration_s() - lead_s - trail_s;
    start_s_ = k_start_ > 0.0 ? (1.0 - r0_) / k_start_ : 0.0;
    start_tau_ = r0_ * start_s_ + 0.5 * k_start_ * start_s_ * start_s_;
    end_s_ = k_end_ > 0.0 ? 1.0 / k_end_ : 0.0;
    end_tau_ = T - 0.5 * end_s_;  // where the end ramp begins (original time less lead_s)
    end_begin_s_ = start_s_ + (end_tau_ - start_tau_);
    duration_s_ = end_begin_s_ + end_s_;
  }

  ReferenceSample sample(double t_s) const override {
    double tau, dtau;
    time_map(t_s, &tau, &dtau);
    ReferenceSample r = original_->sample(lead_s_ + tau);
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
      *tau = end_tau_ + 0.5 * end_s_;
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
  double lead_s_, r0_, k_start_, k_end_;
  double start_s_ = 0.0, start_tau_ = 0.0, end_s_ = 0.0, end_tau_ = 0.0, end_begin_s_ = 0.0;
  double duration_s_ = 0.0;
};

}  // namespace

double time_map_rate_per_s(const ReferenceSample& r, const Model& model, const OcpParams& ocp,
                           double share) {
  const WheelSpeeds u = model.wheel_speeds(r.speed_mps, r.yaw_rate_radps);
  double k = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 2; ++i)
    if (std::abs(u(i)) > 0.0)
      k = std::min(k, share * std::min(ocp.du_max[i], -ocp.du_min[i]) / std::abs(u(i)));
  return k;
}

std::unique_ptr<Trajectory> ramp_moving_ends(std::unique_ptr<Trajectory> original,
                                             const Model& model, const OcpParams& ocp,
                                             const PlatformStart& start, RampReport* report) {
  *report = RampReport{};
  if (!(original->duration_s() > 2.0 * kProbeS)) return original;
  // A standstill at an end is time the platform waits anyway (forward only it cannot: its wheels
  // stay at u_min and it runs ahead): dropped, so the reference starts where it moves.
  const double lead_s = still_s(*original, true);
  const double trail_s = std::min(still_s(*original, false), original->duration_s() - lead_s);
  const double a = lead_s, T = original->duration_s() - lead_s - trail_s;
  if (!(T > 2.0 * kProbeS)) return original;
  const double v0 = original->sample(a + kProbeS).speed_mps;
  const double v1 = original->sample(a + T - kProbeS).speed_mps;
  report->start_speed_mps = v0;
  report->from_speed_mps = start.speed_mps;
  report->end_speed_mps = v1;
  report->lead_still_s = lead_s;
  report->trail_still_s = trail_s;
  // The platform's speed as a share of the reference's (a platform moving the other way, or not
  // at all, starts the ramp from rest).
  const double r0 = std::abs(v0) > kMovingMps ? std::clamp(start.speed_mps / v0, 0.0, 1.0) : 1.0;
  const bool ramp_start = std::abs(v0) > kMovingMps && r0 < 1.0;
  const bool ramp_end = std::abs(v1) > kMovingMps;
  double k_start = ramp_start ? time_map_rate_per_s(original->sample(a + kProbeS), model, ocp, kAccelMargin) : 0.0;
  double k_end = ramp_end ? time_map_rate_per_s(original->sample(a + T - kProbeS), model, ocp, kAccelMargin) : 0.0;
  if (!std::isfinite(k_start)) k_start = 0.0;
  if (!std::isfinite(k_end)) k_end = 0.0;
  // Both ramps must fit in the original: the start's original time plus the end's.
  const double start_tau = k_start > 0.0 ? (1.0 - r0 * r0) / (2.0 * k_start) : 0.0;
  const double end_tau = k_end > 0.0 ? 0.5 / k_end : 0.0;
  if (start_tau + end_tau > T) {
    report->too_short = true;
    k_start = k_end = 0.0;
  }
  if (k_start <= 0.0 && k_end <= 0.0 && lead_s <= 0.0 && trail_s <= 0.0) return original;
  const double old_s = original->duration_s();
  auto ramped =
      std::make_unique<RampedEnds>(std::move(original), lead_s, trail_s, r0, k_start, k_end);
  report->start = k_start > 0.0;
  report->end = k_end > 0.0;
  report->start_ramp_s = ramped->start_ramp_s();
  report->end_ramp_s = ramped->end_ramp_s();
  report->added_s = ramped->duration_s() - old_s;
  return ramped;
}

std::string ramp_text(const RampReport& r) {
  char line[200];
  std::string out;
  if (r.lead_still_s > 0.0 || r.trail_still_s > 0.0) {
    std::snprintf(line, sizeof line, "standstill dropped: %.2f s at the start, %.2f s at the end\n",
                  r.lead_still_s, r.trail_still_s);
    out += line;
  }
  if (r.too_short) {
    std::snprintf(line, sizeof line,
                  "starts at %.3f m/s and ends at %.3f m/s, too short to ramp either end at the "
                  "wheel acceleration bound\n",
                  r.start_speed_mps, r.end_speed_mps);
    return out + line;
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
