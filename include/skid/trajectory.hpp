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
  // False for a geometric path (a file without usable time stamps): its schedule, made at load
  // from trajectory.cruise_speed_mps, is the preparation's to fit within the wheel bounds
  // (prepare_reference rescales it whatever trajectory.feasibility says).
  virtual bool timed() const { return true; }
};

struct CircleParams {
  double diameter_m = 12.0;
  double speed_mps = 0.25;   // keeps both wheels well inside [0.1, 0.8] rad/s
  double laps = 1.0;
  Vec2 center_m = Vec2(0.0, 6.0);  // starts at the origin heading +x, turning left
  double ramp_s = 8.0;  // smooth start from rest / stop at the end (keeps |du| <= 0.2 rad/s^2)
  bool IsValid(std::string* error) const;  // keys "trajectory.circle.*"
  // The YAML keys: f(key, &field) for every field (the config reader walks these).
  template <typename F>
  void for_each_field(F&& f) {
    f("diameter_m", &diameter_m);
    f("speed_mps", &speed_mps);
    f("laps", &laps);
    f("center_m", &center_m);
    f("ramp_s", &ramp_s);
  }
};

// Gerono lemniscate x = A sin(w t), y = B sin(2 w t): 19 x 10 m means A = 9.5, B = 5.
struct LemniscateParams {
  double half_length_m = 9.5;  // A
  double half_width_m = 5.0;   // B
  double period_s = 240.0;     // one lap
  int laps = 1;
  double ramp_s = 8.0;  // smooth start from rest / stop at the end (keeps |du| <= 0.2 rad/s^2)
  bool IsValid(std::string* error) const;  // keys "trajectory.lemniscate.*"
  template <typename F>
  void for_each_field(F&& f) {
    f("half_length_m", &half_length_m);
    f("half_width_m", &half_width_m);
    f("period_s", &period_s);
    f("laps", &laps);
    f("ramp_s", &ramp_s);
  }
};

// What to do with a reference whose wheel speeds or accelerations leave the OCP's bounds
// (skid/feasibility.hpp): warn (report where and by how much, run anyway), reject (refuse to
// start) or rescale (slow it down locally through the infeasible stretches, then warn about what
// slowing cannot fix; docs/rescale.md).
enum class FeasibilityPolicy { kWarn, kReject, kRescale };

// Forward only: what to do with a reference's start from rest and stop at rest, slower than
// the platform can drive (u_min): creep retimes them to the creep speed (skid/feasibility.hpp,
// creep_rest_ends); keep leaves them (the platform runs ahead there: the paper's start).
enum class RestEnds { kCreep, kKeep };

// YAML section "trajectory": a built-in type by name (see trajectory_types()) or a file path.
struct TrajectoryConfig {
  std::string name = "lemniscate";   // circle | lemniscate | multi-lemniscate | file path
                                     // (relative: see apply_config_file)
  CircleParams circle;
  LemniscateParams lemniscate;
  int multi_laps = 3;                // laps of "multi-lemniscate"
  FeasibilityPolicy feasibility = FeasibilityPolicy::kWarn;
  RestEnds rest_ends = RestEnds::kCreep;
  // A geometric path's speed (a file without time stamps: CSV `x,y[,alpha]`, or TUM whose time
  // stamps are all equal), slowed where its curvature needs it and ramped from and to rest.
  double cruise_speed_mps = 0.25;
  // Every built-in type's parameters (also those of types not named, as the config file sets
  // them all); keys "trajectory.*".
  bool IsValid(std::string* error) const;
  // The YAML keys; a struct field is a nested section (trajectory.circle.*).
  template <typename F>
  void for_each_field(F&& f) {
    f("name", &name);
    f("circle", &circle);
    f("lemniscate", &lemniscate);
    f("multi_laps", &multi_laps);
    f("feasibility", &feasibility);
    f("rest_ends", &rest_ends);
    f("cruise_speed_mps", &cruise_speed_mps);
  }
};

// Invalid parameters (IsValid false) throw std::invalid_argument with IsValid's message.
std::unique_ptr<Trajectory> make_circle(const CircleParams& p);
std::unique_ptr<Trajectory> make_lemniscate(const LemniscateParams& p);

// A built-in trajectory type: its name in config files and on command lines, how to build it
// from the config, and how to lengthen the config so that it lasts at least duration_s (more
// laps; benchmarks run longer than one lap).
struct TrajectoryType {
  const char* name;
  std::unique_ptr<Trajectory> (*make)(const TrajectoryConfig& config);
  void (*extend)(TrajectoryConfig* config, double duration_s);
};
// Every built-in type, in the order of help texts (circle, lemniscate, multi-lemniscate).
const std::vector<TrajectoryType>& trajectory_types();
// The built-in type called name; nullptr for any other name (a file path).
const TrajectoryType* find_trajectory_type(const std::string& name);
// "circle | lemniscate | multi-lemniscate" (with the given separator).
std::string trajectory_type_names(const char* separator = " | ");

// The trajectory the config names: validates it (TrajectoryConfig::IsValid), then builds the
// built-in type or loads the file. nullptr and *error on failure; a file that does not load also
// lists the built-in names.
std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& config, std::string* error);
// The same with default parameters: a built-in name or a file path.
std::unique_ptr<Trajectory> make_trajectory(const std::string& name, std::string* error);

}  // namespace skid
