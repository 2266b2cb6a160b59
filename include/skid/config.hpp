// YAML -> typed, validated settings. Every error names the key (e.g. "ocp.u_max[1]: must be
// > u_min[1] (0.1), got 0.05") so a bad file is fixed in one go.
#pragma once
#include <string>
#include <utility>
#include <vector>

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
  // The YAML keys, f(key, &field), in the config files' order (src/config/config_section.hpp walks
  // them).
  template <typename F>
  void for_each_field(F&& f) {
    f("control_rate_hz", &control_rate_hz);
    f("duration_s", &duration_s);
    f("initial_offset", &initial_offset);
  }
};

struct SkidConfig {
  PlatformParams platform;
  OcpParams ocp;
  SolverParams solver;
  EstimatorParams estimator;
  PlantParams plant;
  SimParams sim;
  TrajectoryConfig trajectory;
  // The core's sections, f(section, &params): each params struct lists its own keys.
  template <typename F>
  void for_each_field(F&& f) {
    f("platform", &platform);
    f("ocp", &ocp);
    OcpParams::Drive drive{&ocp};
    f("drive", &drive);
    f("solver", &solver);
    f("estimator", &estimator);
    f("plant", &plant);
    f("sim", &sim);
    f("trajectory", &trajectory);
  }
};

namespace config_yaml {
class Section;  // one YAML mapping being read (src/config/config_section.hpp)
}

// Sections of an application beyond the core's (skid-nmpcd's "daemon", skid-sim's "simulator";
// src/app_config/app_config.hpp), read in the same pass as the core's so that an unknown key
// anywhere
// is still an error. The extension stores what it reads itself and discards it on failure.
class ConfigExtension {
 public:
  virtual ~ConfigExtension() = default;
  // Reads its top-level sections from the document's root.
  virtual void read(config_yaml::Section& root) = 0;
  // After the core's sections are valid: its own sections and the cross-checks with the core's.
  virtual bool validate(const SkidConfig& core, std::string* error) const = 0;
};

// Overlay the YAML text / file on *config (keys absent keep their values). Unknown keys are
// errors: the core knows platform, ocp, solver, estimator, plant, sim and trajectory; an
// application's sections come through `extension` (src/app_config/app_config.hpp wraps this).
// Validates the whole result. Returns false and sets *error on the first problem, leaving
// *config unchanged (all or nothing). An empty document changes nothing.
// YAML shape: one mapping per struct, keys = field names (`ocp: {horizon: 30, q_pose: [20, 20,
// 12]}`); vectors as lists; enums as text, by the names of skid/names.hpp (integrator euler|rk4,
// effort absolute|deviation, solver.backend ipopt|rti, solver.ipopt.hessian
// limited-memory|exact|gauss-newton); solver.ipopt.options a mapping of option name to scalar
// (merged by name). The keys are each params struct's for_each_field, nothing else: a key that
// is not there (a misspelt or a retired one) is an unknown key. config/skid-nmpcd.yaml and
// config/skid-sim.yaml document every key.
// apply_config_yaml keeps a relative trajectory.name file path as given (relative to the working
// directory, like paths on the command line).
bool apply_config_yaml(const std::string& yaml_text, SkidConfig* config, std::string* error,
                       ConfigExtension* extension = nullptr);
// As apply_config_yaml, except: when the file itself sets trajectory.name to a relative path (not
// circle | lemniscate | multi-lemniscate), it is stored joined to the file's folder, not
// normalised (".." keeps its file-system meaning through symlinks):
// (`/etc/skid-nmpc/skid-nmpcd.yaml` with `name: lemniscate.csv` gives
// `/etc/skid-nmpc/lemniscate.csv`; a relative config path stays relative to the working
// directory: `config/skid-nmpcd.yaml` with `name: trajectories/bump.csv` gives
// `config/trajectories/bump.csv`). Absolute paths, built-in names and a name set by an earlier
// overlay are left as they are; plant.vslam_error_file likewise. Errors start with the path.
bool apply_config_file(const std::string& path, SkidConfig* config, std::string* error,
                       ConfigExtension* extension = nullptr);
// Every section's checks (the Params' IsValid) plus cross-checks between sections, e.g.
// estimator.history_s > plant.vslam_latency_s; reads plant.vslam_error_file when it is set.
bool validate(const SkidConfig& config, std::string* error);

// Every key of the configuration with its value as YAML text, in the config files' order (the
// same for_each_field walk that reads them, so a new key is listed without more code); an
// application's
// sections through `extension` (src/app_config/app_config.hpp).
using ConfigEntries = std::vector<std::pair<std::string, std::string>>;
ConfigEntries config_entries(const SkidConfig& config, ConfigExtension* extension = nullptr);
// The entries as one YAML document of nested sections, loadable as a config file.
std::string config_yaml_text(const ConfigEntries& entries);

}  // namespace skid
