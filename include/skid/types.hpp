// Basic fixed-size types shared by every concept.
#pragma once
#include <Eigen/Core>
#include <cmath>

namespace skid {

constexpr int kNx = 3;  // state: [px m, py m, alpha rad] (pose on SE(2), alpha unwrapped)
constexpr int kNu = 2;  // control: [right, left] wheel angular speed [rad/s]

using Vec2 = Eigen::Matrix<double, 2, 1>;
using Vec3 = Eigen::Matrix<double, 3, 1>;
using Pose = Vec3;         // [px m, py m, alpha rad]
using WheelSpeeds = Vec2;  // [right, left] [rad/s]
using Mat33 = Eigen::Matrix<double, 3, 3>;
using Mat32 = Eigen::Matrix<double, 3, 2>;
using Mat55 = Eigen::Matrix<double, 5, 5>;

// Wrap an angle to (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}
// The representative of `a` (mod 2 pi) closest to `near` (keeps headings continuous).
inline double unwrap_near(double a, double near) { return near + wrap_angle(a - near); }

}  // namespace skid
