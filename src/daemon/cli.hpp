// The common start of skid-nmpcd, skid-sim and skid-replay: flags, configuration, trajectory,
// each failure reported on stderr as "<tool>: ..." with the sysexits code of daemon_io.hpp.
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "daemon_io.hpp"
#include "log.hpp"
#include "skid/config.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// -1: go on; otherwise the exit code (0 after --help, kExitUsage for bad flags).
inline int parse_flags(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }
  return -1;
}

// load_config(); 0 or its exit code.
inline int load_config_or_report(const char* tool, const std::vector<std::string>& files,
                                 const std::string& default_file, AppConfig* config) {
  std::string error;
  const int rc = load_config(files, default_file, config, &error);
  if (rc != 0) report(tool, "invalid configuration: %s", error.c_str());
  return rc;
}

// The configured trajectory; 0 or kExitConfig.
inline int make_trajectory_or_report(const char* tool, const SkidConfig& config,
                                     std::unique_ptr<Trajectory>* trajectory) {
  std::string error;
  *trajectory = make_trajectory(config.trajectory, &error);
  if (*trajectory) return 0;
  report(tool, "invalid configuration: trajectory.name: %s", error.c_str());
  return kExitConfig;
}

}  // namespace skid
