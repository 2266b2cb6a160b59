// A configuration reload (SIGHUP, `systemctl reload`; docs/daemon.md, "Reload"): which changed
// keys the running daemon takes over and which only a restart applies. None of the keys it takes
// over moves the platform or touches the real-time loop: they are the status side's.
#pragma once
#include <string>
#include <vector>

#include "app_config/app_config.hpp"

namespace skid {

struct ReloadPlan {
  // "key: old -> new", per changed key.
  std::vector<std::string> applied;  // taken over now
  std::vector<std::string> refused;  // need a restart; not applied
};

// The keys that change at run time.
const std::vector<std::string>& reloadable_keys();
ReloadPlan plan_reload(const AppConfig& running, const AppConfig& next);
// Takes the plan's applied keys from next into *running (the status side's fields only).
void apply_reload(const AppConfig& next, AppConfig* running);

}  // namespace skid
