// The daemon's MissionFactory (operator_server.hpp), apart from the server so that the server
// and its tests link without the daemon's loop (skid_nmpcd); library skid_operator_daemon.
#pragma once
#include "skid-nmpcd/operator/operator_server.hpp"

namespace skid {

// The factory for a copy of `config`: prepare_reference with config.trajectory, then
// make_mission (src/daemon_core/mission.cpp).
MissionFactory daemon_mission_factory(const AppConfig& config);

}  // namespace skid
