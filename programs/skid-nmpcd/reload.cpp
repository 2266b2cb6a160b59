#include "skid-nmpcd/reload.hpp"

#include <algorithm>
#include <map>

namespace skid {

const std::vector<std::string>& reloadable_keys() {
  static const std::vector<std::string> keys = {"daemon.status.log_level",
                                                "daemon.status.warn_throttle_s"};
  return keys;
}

ReloadPlan plan_reload(const AppConfig& running, const AppConfig& next) {
  std::map<std::string, std::string> before;
  for (const auto& [key, value] : config_entries(running)) before[key] = value;
  ReloadPlan plan;
  for (const auto& [key, value] : config_entries(next)) {
    const std::string old = before.count(key) ? before[key] : "(none)";
    if (old == value) continue;
    const std::string line = key + ": " + old + " -> " + value;
    const auto& keys = reloadable_keys();
    (std::find(keys.begin(), keys.end(), key) != keys.end() ? plan.applied : plan.refused).push_back(line);
  }
  return plan;
}

void apply_reload(const AppConfig& next, AppConfig* running) {
  running->daemon.status.log_level = next.daemon.status.log_level;
  running->daemon.status.warn_throttle_s = next.daemon.status.warn_throttle_s;
}

}  // namespace skid
