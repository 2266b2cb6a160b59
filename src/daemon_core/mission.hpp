// A mission: a prepared reference and everything the control cycle needs to track it (its
// controller, whose solver and wheel floor are bound to it, and the table the start gate and the
// recovery search along). Made off the real-time loop (at start-up, or by the operator interface
// for LoadMission), handed to the loop by pointer and swapped in at a cycle boundary; the loop
// never builds or frees one (docs/operator.md, "Missions and the loop").
#pragma once
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "skid/config.hpp"
#include "skid/controller.hpp"
#include "skid/reference.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// Reference positions every kStep_s along a trajectory and the path length to each: the start
// gate's join nearest, a recovery's rejoin search, the mission's progress.
struct JoinTable {
  static constexpr double kStep_s = 0.01;
  std::vector<Eigen::Vector2d> points;
  std::vector<double> arc_m;       // path length from the start to each entry
  std::vector<bool> motion_ends;   // the reference comes to rest or reverses at this entry
  void build(const Trajectory& trajectory);
  // Path length from the start to trajectory time t_s (clamped to the table).
  double arc_at(double t_s) const;
  double length_m() const { return arc_m.empty() ? 0.0 : arc_m.back(); }
};

struct Mission {
  std::string id;
  std::unique_ptr<Trajectory> owned;     // null when the trajectory is borrowed
  const Trajectory* trajectory = nullptr;
  ReferencePrep prep;                    // what preparation did to it (the LoadMission answer)
  std::unique_ptr<Controller> controller;
  JoinTable join;
};

// The mission for a prepared reference (prepare_reference already ran: *prep is its report):
// builds the controller and the join table. nullptr and *error when the controller cannot be
// made. `borrowed` instead of `trajectory`: a reference that outlives the mission (tests, replay).
std::unique_ptr<Mission> make_mission(const std::string& id, std::unique_ptr<Trajectory> trajectory,
                                      const ReferencePrep& prep, const PlatformParams& platform,
                                      const OcpParams& ocp, const SolverParams& solver,
                                      std::string* error);
std::unique_ptr<Mission> make_mission(const std::string& id, const Trajectory& borrowed,
                                      const PlatformParams& platform, const OcpParams& ocp,
                                      const SolverParams& solver, std::string* error);

}  // namespace skid
