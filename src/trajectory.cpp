// Analytic reference trajectories: circle and Gerono lemniscate under a smooth start/stop time warp.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "skid/trajectory.hpp"

namespace skid {
namespace {

// Maps time t to the path parameter s (in "nominal seconds") so the reference starts from rest and
// stops smoothly. s'(t) follows the cubic smoothstep 3x^2 - 2x^3 over [0, ramp], stays 1 in the
// middle and falls back to 0 over the last ramp; s is C2 (s'' = 0 at both ends of each ramp), so the
// feed-forward wheel acceleration is continuous and peaks at 1.5 / ramp times the nominal wheel speed.
class TimeWarp {
 public:
  TimeWarp(double total_param_s, double ramp_s) : total_(total_param_s) {
    // A path shorter than one ramp gets a shorter ramp (peak s' = 1 at the midpoint).
    ramp_ = std::min(std::max(ramp_s, 0.0), total_);
    // Each ramp covers ramp/2 of the parameter, so the duration exceeds it by one ramp.
    duration_ = total_ + ramp_;
  }
  double duration_s() const { return duration_; }
  double total_param_s() const { return total_; }

  // s(t) and s'(t); clamped (at rest) outside [0, duration].
  void eval(double t, double* s, double* sd) const {
    if (!(t > 0.0)) {  // also catches NaN: hold the start
      *s = 0.0;
      *sd = 0.0;
    } else if (t >= duration_) {
      *s = total_;
      *sd = 0.0;
    } else if (t < ramp_) {
      const double x = t / ramp_;
      *s = ramp_ * ramp_integral(x);
      *sd = ramp_speed(x);
    } else if (t > duration_ - ramp_) {
      const double y = (duration_ - t) / ramp_;
      *s = total_ - ramp_ * ramp_integral(y);
      *sd = ramp_speed(y);
    } else {
      *s = 0.5 * ramp_ + (t - ramp_);
      *sd = 1.0;
    }
  }

 private:
  static double ramp_speed(double x) { return x * x * (3.0 - 2.0 * x); }
  static double ramp_integral(double x) { return x * x * x * (1.0 - 0.5 * x); }  // int_0^x

  double total_;
  double ramp_;
  double duration_;
};

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("trajectory: " + what);
}

ReferenceSample make_sample(double x, double y, double alpha, double xd, double yd, double ad) {
  ReferenceSample r;
  r.pose = Pose(x, y, alpha);
  r.rate = Vec3(xd, yd, ad);
  r.speed_mps = xd * std::cos(alpha) + yd * std::sin(alpha);
  r.yaw_rate_radps = ad;
  return r;
}

class CircleTrajectory final : public Trajectory {
 public:
  explicit CircleTrajectory(const CircleParams& p)
      : p_(p),
        radius_m_(0.5 * p.diameter_m),
        warp_(p.laps * 2.0 * M_PI * 0.5 * p.diameter_m / p.speed_mps, p.ramp_s),
        name_("circle") {}

  ReferenceSample sample(double t_s) const override {
    double s, sd;
    warp_.eval(t_s, &s, &sd);
    // Polar angle about the centre = heading: starts below the centre heading +x, turning left.
    const double w = p_.speed_mps / radius_m_;
    const double phi = w * s;
    const double phid = w * sd;
    const double c = std::cos(phi), sn = std::sin(phi);
    return make_sample(p_.center_m.x() + radius_m_ * sn, p_.center_m.y() - radius_m_ * c, phi,
                       radius_m_ * c * phid, radius_m_ * sn * phid, phid);
  }
  double duration_s() const override { return warp_.duration_s(); }
  const std::string& name() const override { return name_; }

 private:
  CircleParams p_;
  double radius_m_;
  TimeWarp warp_;
  std::string name_;
};

class LemniscateTrajectory final : public Trajectory {
 public:
  explicit LemniscateTrajectory(const LemniscateParams& p)
      : p_(p),
        omega_(2.0 * M_PI / p.period_s),
        warp_(p.laps * p.period_s, p.ramp_s),
        name_(p.laps > 1 ? "multi-lemniscate" : "lemniscate") {}

  ReferenceSample sample(double t_s) const override {
    double s, sd;
    warp_.eval(t_s, &s, &sd);
    const double th = omega_ * s;
    const double thd = omega_ * sd;
    const double A = p_.half_length_m, B = p_.half_width_m;
    const double s1 = std::sin(th), c1 = std::cos(th);
    const double s2 = std::sin(2.0 * th), c2 = std::cos(2.0 * th);
    // Tangent dP/dth and its derivative: never zero (where cos th = 0, cos 2th = -1), so the
    // heading is defined even at rest.
    const double tx = A * c1, ty = 2.0 * B * c2;
    const double txd = -A * s1, tyd = -4.0 * B * s2;
    // The heading stays in (-3pi/2, pi/2): atan2 lies in (-pi/2, pi/2) while moving +x (cos th > 0)
    // and in (-3pi/2, -pi/2) while moving -x; both meet at -pi/2 where cos th = 0 (ty = -2B < 0),
    // so picking the representative nearest -pi/2 is continuous over any number of laps.
    const double alpha = unwrap_near(std::atan2(ty, tx), -0.5 * M_PI);
    const double alphad = (tx * tyd - ty * txd) / (tx * tx + ty * ty) * thd;
    return make_sample(A * s1, B * s2, alpha, tx * thd, ty * thd, alphad);
  }
  double duration_s() const override { return warp_.duration_s(); }
  const std::string& name() const override { return name_; }

 private:
  LemniscateParams p_;
  double omega_;
  TimeWarp warp_;
  std::string name_;
};

}  // namespace

// Invalid parameters are a programming/config error: throw std::invalid_argument with the reason.
std::unique_ptr<Trajectory> make_circle(const CircleParams& p) {
  require(std::isfinite(p.diameter_m) && p.diameter_m > 0.0, "circle diameter_m must be > 0");
  require(std::isfinite(p.speed_mps) && p.speed_mps > 0.0, "circle speed_mps must be > 0");
  require(std::isfinite(p.laps) && p.laps > 0.0, "circle laps must be > 0");
  require(std::isfinite(p.ramp_s) && p.ramp_s >= 0.0, "circle ramp_s must be >= 0");
  require(p.center_m.allFinite(), "circle center_m must be finite");
  return std::make_unique<CircleTrajectory>(p);
}

std::unique_ptr<Trajectory> make_lemniscate(const LemniscateParams& p) {
  require(std::isfinite(p.half_length_m) && p.half_length_m > 0.0,
          "lemniscate half_length_m must be > 0");
  require(std::isfinite(p.half_width_m) && p.half_width_m > 0.0,
          "lemniscate half_width_m must be > 0");
  require(std::isfinite(p.period_s) && p.period_s > 0.0, "lemniscate period_s must be > 0");
  require(p.laps >= 1, "lemniscate laps must be >= 1");
  require(std::isfinite(p.ramp_s) && p.ramp_s >= 0.0, "lemniscate ramp_s must be >= 0");
  return std::make_unique<LemniscateTrajectory>(p);
}

std::unique_ptr<Trajectory> make_trajectory(const std::string& name, std::string* error) {
  if (name == "circle") return make_circle(CircleParams{});
  if (name == "lemniscate") return make_lemniscate(LemniscateParams{});
  if (name == "multi-lemniscate") {
    LemniscateParams p;
    p.laps = 3;
    return make_lemniscate(p);
  }
  return load_trajectory_file(name, error);
}

}  // namespace skid
