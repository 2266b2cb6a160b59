// The loop's state as the operator interface reads it (docs/operator.md, "Status"): plain data
// the loop fills every few cycles (DaemonCore::fill_snapshot and the loop's own timing) and
// hands over through a triple buffer (operator_link.hpp).
#pragma once
#include <array>

#include "daemon_core/core.hpp"
#include "daemon_core/mission.hpp"

namespace skid {

// The loop's state for GetStatus and Watch, published every few cycles. Plain data.
struct LoopSnapshot {
  static constexpr int kMaxPlan = CommandPlan::kMaxCommands + 1;
  static constexpr int kMaxResults = 8;
  long sequence = 0;     // +1 per publish
  double time_s = 0.0;   // daemon clock
  State state = State::kWaitData;
  const char* reason = "";       // of the latest mode change (static)
  const char* hold_reason = "";  // why WAIT_DATA / STOP holds: "no mission", "waiting for start", ...
  bool paused = false;
  ShortText mission_id;          // empty: no mission
  double trajectory_time_s = 0.0, duration_s = 0.0, length_m = 0.0, done_m = 0.0;
  bool has_estimate = false;
  Pose estimate = Pose::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Pose reference = Pose::Zero();
  WheelSpeeds command = WheelSpeeds::Zero(), measured = WheelSpeeds::Zero();
  WheelSpeeds u_lower = WheelSpeeds::Zero(), u_max = WheelSpeeds::Zero();
  int plan_size = 0;
  std::array<Pose, kMaxPlan> plan{};
  long cycles = 0, overruns = 0, fallbacks = 0;
  double cycle_p99_us = 0.0, cycle_max_us = 0.0;
  GateHold gate;
  EstimatorReport estimator;
  int result_count = 0;  // valid entries of results, the latest first
  std::array<MissionResult, kMaxResults> results{};
};

}  // namespace skid
