// YAML -> typed, validated settings. Every error names the key (e.g. "ocp.u_max[1]: must be
// > ocp.u_min[1] (0.1), got 0.05") so a bad file is fixed in one go.
#pragma once
#include <string>

#include "skid/controller.hpp"
#include "skid/estimator.hpp"
#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/plant.hpp"
#include "skid/solver.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// What the closed loop in simulated time (skid-eval, closed-loop tests) needs besides the parts.
struct SimParams {
  double control_rate_hz = 1000.0;   // controller cycle; the plant runs at plant.loop_rate_hz
  double duration_s = 0.0;           // 0: the trajectory's own duration
  Pose initial_offset = Pose::Zero();  // start pose relative to the reference start
  bool IsValid(std::string* error) const;
};

struct TrajectoryConfig {
  std::string name = "lemniscate";   // circle | lemniscate | multi-lemniscate | file path
  CircleParams circle;
  LemniscateParams lemniscate;
  int multi_laps = 3;                // laps of "multi-lemniscate"
};

struct SkidConfig {
  PlatformParams platform;
  OcpParams ocp;
  SolverParams solver;
  EstimatorParams estimator;
  PlantParams plant;
  SimParams sim;
  TrajectoryConfig trajectory;
};

// Overlay the YAML text / file on *config (keys absent keep their values). Unknown keys are
// errors. Validates the whole result. Returns false and sets *error on the first problem.
bool apply_config_yaml(const std::string& yaml_text, SkidConfig* config, std::string* error);
bool apply_config_file(const std::string& path, SkidConfig* config, std::string* error);
bool validate(const SkidConfig& config, std::string* error);

// The trajectory the config names (nullptr and *error on failure).
std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& t, std::string* error);

}  // namespace skid
