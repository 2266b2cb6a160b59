// The reference a run uses (docs/references.md): prepared from the source and the platform's
// state at the start by one function every program calls (src/trajectory/reference.cpp).
#pragma once
#include <memory>
#include <string>

#include "skid/creep.hpp"
#include "skid/feasibility.hpp"
#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/ramp.hpp"
#include "skid/rescale.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// What prepare_reference did to a reference.
struct ReferencePrep {
  FeasibilityReport feasibility;  // of the reference the run uses (after ramp, rescale, creep)
  RampReport ramp;
  RescaleReport rescale;
  CreepReport creep;
};

// The moving ends ramped to the platform's state (ramp_moving_ends, with `start`); then
// check_reference with config.feasibility; under kRescale, when the check fails, *trajectory
// replaced by rescale_trajectory's result; then under config.rest_ends == kCreep by
// creep_rest_ends' (forward only); prep->feasibility the check of the final reference (what
// none could fix, warned). True to go on. Every process that runs the reference (daemon,
// simulator, replay, skid-eval) calls this, so that they share one schedule.
bool prepare_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                       const OcpParams& ocp, const TrajectoryConfig& config, ReferencePrep* prep,
                       std::string* error, const PlatformStart& start = PlatformStart{});

// A process that follows the daemon's schedule (the simulator, replay): prepare_reference
// without refusing (under feasibility: reject the daemon reports the refusal itself).
void follow_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                      const OcpParams& ocp, const TrajectoryConfig& config);

// make_trajectory(config) then prepare_reference: the reference a run uses. nullptr and
// *error when the trajectory does not build or prepare_reference refuses it.
std::unique_ptr<Trajectory> make_reference(const PlatformParams& platform, const OcpParams& ocp,
                                           const TrajectoryConfig& config, ReferencePrep* prep,
                                           std::string* error);

// The start-up report of a prepared reference: one line per rescaled stretch, per retimed end
// and per remaining violation, each prefixed by `prefix`; "" when there is nothing to say.
std::string reference_prep_text(const ReferencePrep& prep, const std::string& prefix);

}  // namespace skid
