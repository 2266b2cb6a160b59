// The reference a run uses, prepared from the source and the platform's state at the start
// (docs/references.md): the ends ramped, the policy's check, the rescale and the creep.
#include <cstdio>
#include <string>

#include "skid/reference.hpp"

namespace skid {

bool prepare_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                       const OcpParams& ocp, const TrajectoryConfig& config, ReferencePrep* prep,
                       std::string* error, const PlatformStart& start) {
  *prep = ReferencePrep{};
  const Model model(platform);
  // A geometric path's schedule is ours to make: fitted within the bounds whatever the policy,
  // which then judges what fitting could not fix.
  const bool path = !(*trajectory)->timed();
  *trajectory = ramp_moving_ends(std::move(*trajectory), model, ocp, start, &prep->ramp);
  const FeasibilityPolicy first = path ? FeasibilityPolicy::kWarn : config.feasibility;
  if (!check_reference(**trajectory, platform, ocp, first, &prep->feasibility, error))
    return false;
  bool changed = false;
  if ((path || config.feasibility == FeasibilityPolicy::kRescale) && !prep->feasibility.feasible()) {
    *trajectory = rescale_trajectory(std::move(*trajectory), model, ocp, &prep->rescale);
    changed = true;
  }
  if (config.rest_ends == RestEnds::kCreep) {
    *trajectory = creep_rest_ends(std::move(*trajectory), model, ocp, &prep->creep);
    changed = changed || prep->creep.retimed();
  }
  if (changed) prep->feasibility = check_feasibility(**trajectory, model, ocp);
  if (path && config.feasibility == FeasibilityPolicy::kReject)
    return check_reference(**trajectory, platform, ocp, config.feasibility, &prep->feasibility,
                           error);
  return true;
}

void follow_reference(std::unique_ptr<Trajectory>* trajectory, const PlatformParams& platform,
                      const OcpParams& ocp, const TrajectoryConfig& config) {
  TrajectoryConfig tc = config;
  if (tc.feasibility == FeasibilityPolicy::kReject) tc.feasibility = FeasibilityPolicy::kWarn;
  ReferencePrep prep;
  std::string error;
  prepare_reference(trajectory, platform, ocp, tc, &prep, &error);  // never refuses under warn
}

std::unique_ptr<Trajectory> make_reference(const PlatformParams& platform, const OcpParams& ocp,
                                           const TrajectoryConfig& config, ReferencePrep* prep,
                                           std::string* error) {
  std::unique_ptr<Trajectory> t = make_trajectory(config, error);
  if (!t || !prepare_reference(&t, platform, ocp, config, prep, error)) return nullptr;
  return t;
}

std::string reference_prep_text(const ReferencePrep& prep, const std::string& prefix) {
  std::string text;
  if (prep.ramp.ramped()) text += ramp_text(prep.ramp);
  if (prep.rescale.rescaled()) text += rescale_text(prep.rescale);
  if (prep.creep.retimed()) text += creep_text(prep.creep);
  if (!prep.feasibility.feasible()) {
    char share[96];
    std::snprintf(share, sizeof share, " for %.0f %% of its duration",
                  100.0 * prep.feasibility.outside_share);
    text += std::string("outside the wheel bounds") +
            (prep.rescale.rescaled() ? " after rescaling" : "") + share + ":\n";
    text += feasibility_text(prep.feasibility);
  }
  std::string out;
  std::size_t b = 0;
  while (b < text.size()) {
    const std::size_t e = text.find('\n', b);
    const std::size_t end = e == std::string::npos ? text.size() : e;
    out += prefix + text.substr(b, end - b) + "\n";
    b = end + 1;
  }
  return out;
}

}  // namespace skid
