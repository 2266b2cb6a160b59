// Analytic reference trajectories: circle and Gerono lemniscate under a smooth start/stop time
// warp.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "skid/check.hpp"
#include "skid/trajectory.hpp"
#include "skid/trajectory_file.hpp"

namespace skid {
namespace {

// Maps time t to the path parameter s (in "nominal seconds") so the reference starts from rest and
// stops smoothly. s'(t) follows the cubic smoothstep 3x^2 - 2x^3 over [0, ramp], stays 1 in the
// middle and falls back to 0 over the last ramp; s is C2 (s'' = 0 at both ends of each ramp), so
// the
// feed-forward wheel acceleration is continuous and peaks at 1.5 / ramp times the nominal wheel
// speed.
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

// Parameters are checked where they enter (TrajectoryConfig::IsValid at config load); direct
// callers with bad parameters get the same message as an exception.
template <typename P>
void require_valid(const P& p) {
  std::string error;
  if (!p.IsValid(&error)) throw std::invalid_argument(error);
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

bool CircleParams::IsValid(std::string* error) const {
  Check c("trajectory.circle", error);
  c.positive("diameter_m", diameter_m);
  c.positive("speed_mps", speed_mps);
  c.positive("laps", laps);
  c.each_finite("center_m", center_m);
  c.non_negative("ramp_s", ramp_s);
  return c.ok();
}

bool LemniscateParams::IsValid(std::string* error) const {
  Check c("trajectory.lemniscate", error);
  c.positive("half_length_m", half_length_m);
  c.positive("half_width_m", half_width_m);
  c.positive("period_s", period_s);
  c.int_range("laps", laps, 1, 1000000);
  c.non_negative("ramp_s", ramp_s);
  return c.ok();
}

std::unique_ptr<Trajectory> make_circle(const CircleParams& p) {
  require_valid(p);
  return std::make_unique<CircleTrajectory>(p);
}

std::unique_ptr<Trajectory> make_lemniscate(const LemniscateParams& p) {
  require_valid(p);
  return std::make_unique<LemniscateTrajectory>(p);
}

// --- registry -----------------------------------------------------------------------------------

namespace {

// Laps so that a lap of lap_s plus both ramps lasts at least duration_s.
double laps_for(double duration_s, double lap_s, double ramp_s) {
  return std::ceil((duration_s + 2.0 * ramp_s) / lap_s);
}

std::unique_ptr<Trajectory> make_circle_from(const TrajectoryConfig& c) {
  return make_circle(c.circle);
}
void extend_circle(TrajectoryConfig* c, double duration_s) {
  const CircleParams& p = c->circle;
  const double lap_s = M_PI * p.diameter_m / p.speed_mps;
  c->circle.laps = std::max(p.laps, laps_for(duration_s, lap_s, p.ramp_s));
}

std::unique_ptr<Trajectory> make_lemniscate_from(const TrajectoryConfig& c) {
  return make_lemniscate(c.lemniscate);
}
std::unique_ptr<Trajectory> make_multi_lemniscate_from(const TrajectoryConfig& c) {
  LemniscateParams p = c.lemniscate;
  p.laps = c.multi_laps;
  return make_lemniscate(p);
}
// One rule for both lemniscate types: the lap count of either may be the one in use.
void extend_lemniscate(TrajectoryConfig* c, double duration_s) {
  const LemniscateParams& p = c->lemniscate;
  const int laps = static_cast<int>(laps_for(duration_s, p.period_s, p.ramp_s));
  c->lemniscate.laps = std::max(p.laps, laps);
  c->multi_laps = std::max(c->multi_laps, laps);
}

}  // namespace

// Adding a built-in trajectory type touches two files: its parameters (a struct with IsValid and
// for_each_field, and a member of TrajectoryConfig) in include/skid/trajectory.hpp, and its
// implementation plus one row of this table in this file. Config files, command lines and the
// tools read the names from here.
const std::vector<TrajectoryType>& trajectory_types() {
  static const std::vector<TrajectoryType> kTypes = {
      {"circle", make_circle_from, extend_circle},
      {"lemniscate", make_lemniscate_from, extend_lemniscate},
      {"multi-lemniscate", make_multi_lemniscate_from, extend_lemniscate},
  };
  return kTypes;
}

const TrajectoryType* find_trajectory_type(const std::string& name) {
  for (const TrajectoryType& t : trajectory_types())
    if (name == t.name) return &t;
  return nullptr;
}

std::string trajectory_type_names(const char* separator) {
  std::string all;
  for (const TrajectoryType& t : trajectory_types()) {
    if (!all.empty()) all += separator;
    all += t.name;
  }
  return all;
}

bool TrajectoryConfig::IsValid(std::string* error) const {
  Check c("trajectory", error);
  c.require_text("name", !name.empty(), trajectory_type_names(", ") + " or a file path",
                 "''");
  if (!c.ok()) return false;
  if (!circle.IsValid(error) || !lemniscate.IsValid(error)) return false;
  Check m("trajectory", error);
  m.int_range("multi_laps", multi_laps, 1, 1000000);
  // u_max 0.8 rad/s at the 0.5 m wheel radius is 0.4 m/s; 2 m/s leaves room for other platforms.
  m.range("cruise_speed_mps", cruise_speed_mps, 0.0, 2.0, /*lo_open=*/true);
  return m.ok();
}

std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& config, std::string* error) {
  std::string e;
  if (!config.IsValid(&e)) {
    if (error) *error = e;
    return nullptr;
  }
  if (const TrajectoryType* type = find_trajectory_type(config.name)) return type->make(config);
  std::unique_ptr<Trajectory> file = load_trajectory_file(config.name, &e, config.cruise_speed_mps);
  if (!file && error) {
    *error = e + " (trajectory.name is a file path or one of " + trajectory_type_names() + ")";
  }
  return file;
}

std::unique_ptr<Trajectory> make_trajectory(const std::string& name, std::string* error) {
  TrajectoryConfig config;
  config.name = name;
  return make_trajectory(config, error);
}

}  // namespace skid
