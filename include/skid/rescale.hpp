// trajectory.feasibility: rescale (docs/rescale.md): the same path on a slower schedule where
// the reference leaves the wheel bounds (src/trajectory/rescale.cpp).
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "skid/model.hpp"
#include "skid/ocp.hpp"
#include "skid/trajectory.hpp"

namespace skid {

// One stretch the rescale slowed (docs/rescale.md): original times [t_begin_s, t_end_s], now
// [new_begin_s, new_end_s]; the speed ratio ds/dt of the new schedule down to min_ratio there.
struct RescaleStretch {
  double t_begin_s = 0.0, t_end_s = 0.0;
  double new_begin_s = 0.0, new_end_s = 0.0;
  double min_ratio = 1.0, min_ratio_t_s = 0.0;  // the slowest point (original time)
  double added_s() const { return (new_end_s - new_begin_s) - (t_end_s - t_begin_s); }
};

struct RescaleReport {
  std::vector<RescaleStretch> stretches;
  double added_s = 0.0;  // the whole trajectory's new duration minus its old one
  bool rescaled() const { return !stretches.empty(); }
};

// The same path on a slower schedule (a time map s(t), never faster than the original: 0 <
// ds/dt <= 1) so that its feed-forward wheel speeds stay within [u_lower, u_max] and their rates
// within [du_min, du_max] where the original leaves them, with 10 % margin: the velocity limits
// along the path through the model's J, then a backward pass (can it still slow down in time?)
// and a forward pass (can it speed up that fast?) over the path, in the manner of time-optimal
// path parameterisation. u_min forward only is not a limit slowing can meet (the inner wheel of
// a turn slows with the outer one, a reverse leg stays reversed): it is left out of the limits
// and stays in the feasibility report of the result (warned). The result owns `original`; its
// name is the original's.
std::unique_ptr<Trajectory> rescale_trajectory(std::unique_ptr<Trajectory> original,
                                               const Model& model, const OcpParams& ocp,
                                               RescaleReport* report);

// "not slowed" or one line per stretch:
// "t 20.10-24.00 s (now 20.10-26.30 s): slowed to 45 % at 22.00 s, +2.30 s", then the total.
std::string rescale_text(const RescaleReport& report);

}  // namespace skid
