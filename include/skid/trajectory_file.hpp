// Trajectories from files and from rows of numbers (src/trajectory/trajectory_file.cpp): CSV or
// TUM parsed, then interpolated by natural cubic splines (C2) with analytic rates.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "skid/trajectory.hpp"

namespace skid {

// Loads CSV (`t,x,y` or `t,x,y,alpha`) or TUM (`t tx ty tz qx qy qz qw`, `#` comments) and
// interpolates it smoothly (C2). Without a heading (CSV `t,x,y`, or TUM with only identity
// quaternions) the heading is the direction of motion, and where the path is slow (start,
// pauses, end) the tangent of the path's geometry on the side of the motion
// (docs/references.md, "Heading").
// A geometric path (CSV `x,y` or `x,y,alpha`, or TUM whose time stamps are all equal) is timed
// at cruise_speed_mps along its arc length (Trajectory::timed() false; prepare_reference ramps
// its ends and fits it within the wheel bounds).
// On failure returns nullptr and sets *error (naming the line).
std::unique_ptr<Trajectory> load_trajectory_file(const std::string& path, std::string* error,
                                                 double cruise_speed_mps = 0.25);

// The rows of a trajectory given as data instead of a file (the operator interface's inline
// points, docs/operator.md): t empty for a geometric path (then timed along its arc length at
// cruise_speed_mps, smoothed as a file's path is), alpha empty for a heading from the motion.
// Built exactly as load_trajectory_file builds a file's rows; `name` names the trajectory and
// starts every error ("<name>: point 3: ..."). nullptr and *error for rows a file could not have.
struct TrajectoryRows {
  std::vector<double> t, x, y, alpha;
};
std::unique_ptr<Trajectory> make_trajectory_from_rows(const TrajectoryRows& rows,
                                                      const std::string& name, std::string* error,
                                                      double cruise_speed_mps = 0.25);

}  // namespace skid
