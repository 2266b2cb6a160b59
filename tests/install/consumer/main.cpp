// Consumer of the installed skid_nmpc package: checks a model rate against the hand-written
// skid-steer formula and loads a YAML overlay (so the Ipopt / yaml-cpp link lines are exercised
// through skid::core). Exit code 0 only when both are right.
#include <cmath>
#include <cstdio>
#include <string>

#include "skid/config.hpp"
#include "skid/model.hpp"

int main() {
  skid::PlatformParams p;
  p.wheel_radius_m = 0.4;
  p.half_track_m = 1.1;
  const skid::Model model(p);
  // Wheel speeds far above the dead zone (0.05 rad/s, width 0.01), where g(u) = u to rounding.
  const skid::Pose x(1.0, -2.0, 0.7);
  const skid::WheelSpeeds u(3.0, 2.0);
  const skid::Vec3 f = model.rate(x, u);
  const double v_mps = p.wheel_radius_m * (u(0) + u(1)) / 2.0;
  const double w_radps = p.wheel_radius_m * (u(0) - u(1)) / (2.0 * p.half_track_m);
  const skid::Vec3 expected(v_mps * std::cos(x(2)), v_mps * std::sin(x(2)), w_radps);
  const double err = (f - expected).cwiseAbs().maxCoeff();
  if (!(err < 1e-9)) {
    std::fprintf(stderr, "rate [%g %g %g], expected [%g %g %g] (err %g)\n", f(0), f(1), f(2),
                 expected(0), expected(1), expected(2), err);
    return 1;
  }

  skid::SkidConfig config;
  std::string error;
  if (!skid::apply_config_yaml("platform: {wheel_radius_m: 0.45}\n", &config, &error) ||
      config.platform.wheel_radius_m != 0.45) {
    std::fprintf(stderr, "apply_config_yaml failed: %s\n", error.c_str());
    return 1;
  }
  if (skid::apply_config_yaml("platform: {wheel_radius_m: -1}\n", &config, &error)) {
    std::fprintf(stderr, "apply_config_yaml accepted a negative wheel radius\n");
    return 1;
  }
  std::printf("skid_nmpc consumer: rate error %.3g, config ok\n", err);
  return 0;
}
