// Motion on SE(2) shared by the estimator (odometry) and the simulated plant: the exact pose after
// a constant body twist. Geometry only; neither the controller's model nor the plant's physics.
#pragma once
#include <cmath>

#include "skid/types.hpp"

namespace skid {

// Pose after moving for dt_s [s] from p with the constant body twist vx, vy [m/s], wz [rad/s]
// (the exponential map; series near wz dt = 0, where sin(th)/th and (1 - cos(th))/th are 0/0).
inline Pose se2_step(const Pose& p, double vx, double vy, double wz, double dt_s) {
  const double th = wz * dt_s;
  double s_over, c_over;  // sin(th)/th and (1 - cos(th))/th
  if (std::abs(th) < 1e-6) {
    s_over = 1.0 - th * th / 6.0;
    c_over = th / 2.0 - th * th * th / 24.0;
  } else {
    s_over = std::sin(th) / th;
    c_over = (1.0 - std::cos(th)) / th;
  }
  const double dx = (vx * s_over - vy * c_over) * dt_s;  // body-frame displacement
  const double dy = (vx * c_over + vy * s_over) * dt_s;
  const double ca = std::cos(p.z()), sa = std::sin(p.z());
  return Pose(p.x() + ca * dx - sa * dy, p.y() + sa * dx + ca * dy, p.z() + th);
}

// Pose `offset` (expressed in the frame of `p`) in the frame `p` is in: p composed with offset.
inline Pose se2_compose(const Pose& p, const Pose& offset) {
  const double c = std::cos(p.z()), s = std::sin(p.z());
  return Pose(p.x() + c * offset.x() - s * offset.y(), p.y() + s * offset.x() + c * offset.y(),
              p.z() + offset.z());
}

}  // namespace skid
