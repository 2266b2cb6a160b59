// Problem builders shared by the solver tests: random OCP inputs drawn from a fixed-seed engine
// (the same engine state gives the same case in every test and run).
#pragma once
#include <random>

#include "skid/model.hpp"
#include "skid/ocp.hpp"

namespace skid::test {

// A reference arc at a random speed v [m/s] and yaw rate w [rad/s] from a random pose, with its
// feed-forward; the measured pose near its start and measured wheel speeds within the bounds.
inline OcpInput random_arc_input(const Model& model, const OcpParams& ocp, std::mt19937* rng) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(*rng); };
  OcpInput in;
  in.ref.resize(ocp.horizon);
  const double v = uni(0.1, 0.38), w = uni(-0.06, 0.06);
  Pose p(uni(-20, 20), uni(-20, 20), uni(-3, 3));
  for (int k = 0; k <= ocp.horizon; ++k) {
    in.ref.pose[k] = p;
    in.ref.rate[k] = Vec3(v * std::cos(p[2]), v * std::sin(p[2]), w);
    in.ref.u_ff[k] = model.wheel_speeds(v, w);
    p += ocp.stage_dt_s * in.ref.rate[k];
  }
  in.x0 = in.ref.pose[0] + Pose(uni(-0.3, 0.3), uni(-0.3, 0.3), uni(-0.15, 0.15));
  in.u0 = WheelSpeeds(uni(ocp.u_min[0], ocp.u_max[0]), uni(ocp.u_min[1], ocp.u_max[1]));
  return in;
}

// Guess: hold the measured wheel speeds from the measured pose.
inline Plan hold_measured_guess(const Model& model, const OcpParams& ocp, const OcpInput& in) {
  Plan g;
  g.resize(ocp.horizon);
  g.x[0] = in.x0;
  for (int k = 0; k < ocp.horizon; ++k) {
    g.u[k] = in.u0;
    g.x[k + 1] = model.step(ocp.integrator, g.x[k], g.u[k], ocp.stage_dt_s);
  }
  return g;
}

}  // namespace skid::test
