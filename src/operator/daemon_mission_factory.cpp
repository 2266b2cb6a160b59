// The daemon's MissionFactory (operator_server.hpp): apart from the server so that the server
// and its tests link without skid_daemon's make_mission.
#include "operator_server.hpp"
#include "skid/feasibility.hpp"

namespace skid {

MissionFactory daemon_mission_factory(const AppConfig& config) {
  return [&config](const std::string& id, std::unique_ptr<Trajectory> trajectory,
                   std::string* error, bool* refused) -> std::unique_ptr<Mission> {
    ReferencePrep prep;
    // The platform at rest: a mission starts through the start gate, from a stop.
    if (!prepare_reference(&trajectory, config.platform, config.ocp, config.trajectory, &prep,
                           error)) {
      *refused = true;
      // The report's first lines (docs/operator.md, "Errors").
      const std::string report = reference_prep_text(prep, "  ");
      size_t cut = 0;
      for (int line = 0; line < 4 && cut != std::string::npos; ++line)
        cut = report.find('\n', cut == 0 ? 0 : cut + 1);
      if (!report.empty()) *error += "\n" + report.substr(0, cut);
      return nullptr;
    }
    *refused = false;
    return make_mission(id, std::move(trajectory), prep, config.platform, config.ocp,
                        config.solver, error);
  };
}

}  // namespace skid
