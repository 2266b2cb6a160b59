// DaemonCore::fill_snapshot: the core's state as the operator interface shows it.
#include <algorithm>

#include "daemon_core/core.hpp"
#include "daemon_core/loop_snapshot.hpp"

namespace skid {

void DaemonCore::fill_snapshot(double now_s, LoopSnapshot* s) const {
  s->time_s = now_s;
  s->state = mode_.state;
  s->reason = mode_.reason;  // the newest change's, also once the record is full
  s->hold_reason = hold_reason();
  s->paused = paused();
  s->mission_id.set(mission_ ? mission_->id.c_str() : "");
  s->trajectory_time_s = clock_.time_s();
  s->duration_s = mission_ ? traj().duration_s() : 0.0;
  s->length_m = mission_ ? mission_->join.length_m() : 0.0;
  s->done_m = mission_ ? mission_->join.arc_at(clock_.time_s()) : 0.0;
  s->has_estimate = estimator_.has_pose();
  s->estimate = s->has_estimate ? estimator_.estimate(now_s) : Pose::Zero();
  s->covariance = estimator_.covariance().topLeftCorner<3, 3>();
  s->reference = mission_ ? traj().sample(clock_.time_s()).pose : Pose::Zero();
  s->command = shaper_.last();
  s->measured = wheels_;
  s->u_lower = mission_ ? floor_at(clock_.time_s()) : ocp_.u_lower();
  s->u_max = ocp_.u_max;
  s->plan_size = 0;
  if (mission_ && moving()) {
    const Plan& plan = mission_->controller->solver_plan();
    s->plan_size = static_cast<int>(std::min<size_t>(plan.x.size(), LoopSnapshot::kMaxPlan));
    for (int k = 0; k < s->plan_size; ++k) s->plan[static_cast<size_t>(k)] = plan.x[static_cast<size_t>(k)];
  }
  s->fallbacks = c_.fallbacks;
  s->gate = gate_;
  s->estimator = estimator_report();
  const int n = static_cast<int>(std::min<size_t>(results_.size(), LoopSnapshot::kMaxResults));
  s->result_count = n;
  for (int i = 0; i < n; ++i) s->results[static_cast<size_t>(i)] = results_[results_.size() - 1 - static_cast<size_t>(i)];
}

}  // namespace skid
