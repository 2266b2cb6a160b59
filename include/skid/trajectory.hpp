// Reference trajectories: pose and pose rate at any time.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "skid/types.hpp"

namespace skid {

struct ReferenceSample {
  Pose pose = Pose::Zero();      // [m, m, rad], alpha continuous (unwrapped) along the path
  Vec3 rate = Vec3::Zero();      // world-frame [m/s, m/s, rad/s]
  double speed_mps = 0.0;        // signed speed along the heading
  double yaw_rate_radps = 0.0;   // = rate(2)
};

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  // Sample at time t_s; before 0 holds the start, after duration_s() holds the end at rest.
  virtual ReferenceSample sample(double t_s) const = 0;
  virtual double duration_s() const = 0;
  virtual const std::string& name() const = 0;
};

struct CircleParams {
  double diameter_m = 12.0;
  double speed_mps = 0.25;   // keeps both wheels well inside [0.1, 0.8] rad/s
  double laps = 1.0;
  Vec2 center_m = Vec2(0.0, 6.0);  // starts at the origin heading +x, turning left
  double ramp_s = 8.0;  // smooth start from rest / stop at the end (keeps |du| <= 0.2 rad/s^2)
};

// Gerono lemniscate x = A sin(w t), y = B sin(2 w t): 19 x 10 m means A = 9.5, B = 5.
struct LemniscateParams {
  double half_length_m = 9.5;  // A
  double half_width_m = 5.0;   // B
  double period_s = 240.0;     // one lap
  int laps = 1;
  double ramp_s = 8.0;  // smooth start from rest / stop at the end (keeps |du| <= 0.2 rad/s^2)
};

std::unique_ptr<Trajectory> make_circle(const CircleParams& p);
std::unique_ptr<Trajectory> make_lemniscate(const LemniscateParams& p);
// Loads CSV (`t,x,y` or `t,x,y,alpha`) or TUM (`t tx ty tz qx qy qz qw`, `#` comments) and
// interpolates it smoothly (C2). On failure returns nullptr and sets *error (naming the line).
std::unique_ptr<Trajectory> load_trajectory_file(const std::string& path, std::string* error);
// "circle" | "lemniscate" | "multi-lemniscate" | a file path.
std::unique_ptr<Trajectory> make_trajectory(const std::string& name, std::string* error);

}  // namespace skid
