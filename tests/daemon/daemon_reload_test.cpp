// A configuration reload (docs/daemon.md, "Reload"): a changed key the daemon takes over at run
// time is applied, any other changed key is named as needing a restart and left as it runs.
#include <gtest/gtest.h>

#include <string>

#include "app_config/app_config.hpp"
#include "skid-nmpcd/reload.hpp"

namespace skid {
namespace {

AppConfig with(const std::string& yaml) {
  AppConfig c;
  std::string error;
  EXPECT_TRUE(apply_config_yaml(yaml, &c, &error)) << error;
  return c;
}

TEST(Reload, NoChangeIsNothingToDo) {
  const ReloadPlan plan = plan_reload(AppConfig{}, AppConfig{});
  EXPECT_TRUE(plan.applied.empty());
  EXPECT_TRUE(plan.refused.empty());
}

TEST(Reload, TheStatusSideKeysApplyTheRestNeedARestart) {
  const AppConfig running;
  const AppConfig next = with(
      "daemon: {status: {log_level: debug, warn_throttle_s: 5}, wheel_timeout_s: 0.2}\n"
      "ocp: {horizon: 20}\noperator: {lease_timeout_s: 4}\n");
  const ReloadPlan plan = plan_reload(running, next);
  ASSERT_EQ(plan.applied.size(), 2u);
  EXPECT_EQ(plan.applied[0], "daemon.status.log_level: 'info' -> 'debug'");
  EXPECT_EQ(plan.applied[1], "daemon.status.warn_throttle_s: 1 -> 5");
  ASSERT_EQ(plan.refused.size(), 3u);
  EXPECT_EQ(plan.refused[0], "ocp.horizon: 30 -> 20");
  EXPECT_EQ(plan.refused[1], "daemon.wheel_timeout_s: 0.1 -> 0.2");
  EXPECT_EQ(plan.refused[2], "operator.lease_timeout_s: 2 -> 4");
  AppConfig applied = running;
  apply_reload(next, &applied);
  EXPECT_EQ(applied.daemon.status.log_level, "debug");
  EXPECT_EQ(applied.daemon.status.warn_throttle_s, 5.0);
  EXPECT_EQ(applied.ocp.horizon, running.ocp.horizon);  // a restart's, not the reload's
  EXPECT_EQ(applied.daemon.wheel_timeout_s, running.daemon.wheel_timeout_s);
}

// Every key the reload takes over is a real key of the configuration's listing (a renamed key
// would otherwise never apply and never be refused).
TEST(Reload, ReloadableKeysAreKeys) {
  const ConfigEntries all = config_entries(AppConfig{});
  for (const std::string& key : reloadable_keys()) {
    bool found = false;
    for (const auto& kv : all) found = found || kv.first == key;
    EXPECT_TRUE(found) << key;
  }
}

}  // namespace
}  // namespace skid
