// A LoadMission request to a trajectory (docs/operator.md, "LoadMission"): the inline points'
// checks, the file or the points built as a trajectory file would be, the speed limit and the
// start-relative frame. Everything here runs on a gRPC thread, never on the real-time loop.
#pragma once
#include <memory>
#include <string>

#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"
#include "skid/types.hpp"
#include "skid/operator/v1/operator.pb.h"

namespace skid {

namespace operator_v1 = ::skid::operator_::v1;

// The inline points' rules: count in [2, max_points], every value finite, timed: t_s strictly
// increasing, alpha_rad on every point or on none. "" when they hold, else one line naming the
// point index and the rule ("point 3: t_s 1.5 does not increase (point 2: 2); ...").
std::string check_points(const operator_v1::Points& points, int max_points);

// The request's direction against the configured one: "" or why it is refused ("the daemon
// drives forward_only (drive.direction); ...").
std::string check_direction(operator_v1::Direction requested, DriveDirection configured);

// The trajectory of the request in its own frame (the file's or the points'), a geometric path
// timed at its cruise speed (points.cruise_speed_mps, else `cruise_speed_mps`; capped by
// max_speed_mps when that is > 0), a timed one slowed uniformly to max_speed_mps when it is
// faster somewhere. nullptr and *error when the file or the points do not make a trajectory.
std::unique_ptr<Trajectory> trajectory_of_request(const operator_v1::LoadMissionRequest& request,
                                                  double cruise_speed_mps, std::string* error);

// The same trajectory moved rigidly so that its start pose is `anchor` (position and heading):
// FRAME_START_RELATIVE's points are relative to where the platform is when the mission starts.
std::unique_ptr<Trajectory> anchor_trajectory(std::unique_ptr<Trajectory> trajectory,
                                              const Pose& anchor);

// A trajectory that samples `source` (shared, read only): the missions prepared from one loaded
// trajectory (at rest, for a moving platform, anchored) share it rather than build it again.
std::unique_ptr<Trajectory> shared_view(std::shared_ptr<const Trajectory> source);

// The largest |speed| along a trajectory, sampled every 10 ms.
double peak_speed_mps(const Trajectory& trajectory);

}  // namespace skid
