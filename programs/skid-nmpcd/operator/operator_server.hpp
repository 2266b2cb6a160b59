// skid-nmpcd's operator interface (docs/operator.md): the gRPC service of
// proto/skid/operator/v1/operator.proto on threads of its own, never the real-time loop. It
// prepares missions (MissionFactory), hands commands to the loop through an OperatorLink and
// waits for their acknowledgement, keeps the lease and its heartbeat, and serves the loop's
// snapshots as Status.
#pragma once
#include <functional>
#include <memory>
#include <string>

#include "app_config/app_config.hpp"
#include "runtime/log.hpp"
#include "daemon_core/mission.hpp"
#include "skid-nmpcd/operator_link.hpp"
#include "skid/reference.hpp"

namespace skid {

// A prepared mission for a trajectory (prepare_reference from the platform's state `start`, then
// make_mission), or null with *error; *refused true when the reference itself is refused
// (trajectory.feasibility: reject: INVALID_ARGUMENT) rather than the controller failing to
// build (INTERNAL).
using MissionFactory = std::function<std::unique_ptr<Mission>(
    const std::string& id, std::unique_ptr<Trajectory> trajectory, const PlatformStart& start,
    std::string* error, bool* refused)>;

class OperatorServer {
 public:
  // Called from the server's threads (several at once): must be thread-safe, as the daemon's
  // Log is (one fprintf per line).
  using LogFn = std::function<void(LogLevel, const std::string&)>;
  // missions_allowed false (solver.threading: async): LoadMission and a Start of a new mission
  // are refused with FAILED_PRECONDITION; Start of the start-up mission, Pause, Resume, Abort
  // and the reads work.
  OperatorServer(const AppConfig& config, OperatorLink* link, LogFn log, bool missions_allowed,
                 MissionFactory factory);
  ~OperatorServer();  // stop()
  OperatorServer(const OperatorServer&) = delete;
  OperatorServer& operator=(const OperatorServer&) = delete;

  // Reads the credential files, binds operator.listen and starts the threads. False and *error
  // (naming the file or the address) otherwise; nothing is left running then. Under
  // operator.enabled: false it does nothing and succeeds (port() stays 0).
  bool start(std::string* error);
  // The bound port (operator.listen with port 0 picks a free one); 0 before start().
  int port() const;
  // Ends every call (Watch streams too), joins the threads and frees the retired missions and
  // the loaded one. Call it after the loop has stopped so that every mission the loop let go is
  // freed here. Idempotent.
  void stop();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace skid
