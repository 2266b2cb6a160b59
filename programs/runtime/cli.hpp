// The common start of skid-nmpcd, skid-sim and skid-replay: flags and configuration (the
// tools' convention, programs/runtime/tool_cli.hpp) and the configured trajectory, each failure
// reported
// on stderr as "<tool>: ..." with its sysexits code.
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "runtime/daemon_io.hpp"
#include "runtime/log.hpp"
#include "skid/config.hpp"
#include "skid/trajectory.hpp"
#include "runtime/tool_cli.hpp"

namespace skid {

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
