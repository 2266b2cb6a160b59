// The daemon's MissionFactory: prepare_reference, then make_mission.
#include "skid-nmpcd/operator/daemon_mission_factory.hpp"
#include "skid/reference.hpp"

#include <sstream>

namespace skid {

MissionFactory daemon_mission_factory(const AppConfig& config) {
  return [config](const std::string& id, std::unique_ptr<Trajectory> trajectory,
                   const PlatformStart& start, std::string* error,
                   bool* refused) -> std::unique_ptr<Mission> {
    ReferencePrep prep;
    if (!prepare_reference(&trajectory, config.platform, config.ocp, config.trajectory, &prep,
                           error, start)) {
      *refused = true;
      // The report's first lines (docs/operator.md, "LoadMission").
      std::istringstream report(reference_prep_text(prep, "  "));
      std::string line;
      for (int n = 0; n < 4 && std::getline(report, line); ++n) *error += "\n" + line;
      return nullptr;
    }
    *refused = false;
    return make_mission(id, std::move(trajectory), prep, config.platform, config.ocp,
                        config.solver, error);
  };
}

}  // namespace skid
