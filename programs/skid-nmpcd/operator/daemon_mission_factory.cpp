// The daemon's MissionFactory (operator_server.hpp): apart from the server so that the server
// and its tests link without the daemon's loop (skid_nmpcd).
#include "skid-nmpcd/operator/operator_server.hpp"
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
