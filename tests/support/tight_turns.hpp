// A file path with two quarter turns too tight for the inner wheel at the path's speed (the
// feasibility and rescale tests). Header-only, in the tests' support folder.
#pragma once
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <string>

namespace skid {

struct TightTurns {
  std::string path;
  double arc_begin_s[2], arc_end_s[2];  // left turn, then right turn
};

// A file path at 0.25 m/s (smooth 8 s ramps from and to rest): 8 m straight, a quarter turn left
// of radius 1 m, 8 m, a quarter turn right of radius 1 m, 8 m. At 0.25 m/s the inner wheel of a
// 1 m turn runs at (v - c v / R) / r = 0.025 rad/s, far below u_min = 0.1 rad/s.
inline TightTurns write_tight_turns() {
  const double v_mps = 0.25, ramp_s = 8.0, radius_m = 1.0, straight_m = 8.0;
  const double arc_m = 0.5 * M_PI * radius_m;
  const double length_m = 3.0 * straight_m + 2.0 * arc_m;
  const double dt = 0.001;
  TightTurns out{::testing::TempDir() + "skid_feas_" + std::to_string(::getpid()) + ".csv", {}, {}};
  std::ofstream f(out.path);
  f << std::setprecision(12) << "t,x,y\n";
  double s = 0.0, x = 0.0, y = 0.0, a = 0.0, t = 0.0;
  const double stop_s = length_m - 0.5 * v_mps * ramp_s;  // where the stop ramp begins
  double t_stop = -1.0;
  for (int i = 0; s < length_m; ++i, t += dt) {
    if (i % 100 == 0) f << t << "," << x << "," << y << "\n";
    double v = v_mps;
    if (t < ramp_s) v = v_mps * 0.5 * (1.0 - std::cos(M_PI * t / ramp_s));
    if (s >= stop_s && t_stop < 0.0) t_stop = t;
    if (t_stop >= 0.0) v = std::max(1e-3, v_mps * 0.5 * (1.0 + std::cos(M_PI * (t - t_stop) / ramp_s)));
    const double s1 = straight_m, s2 = s1 + arc_m, s3 = s2 + straight_m, s4 = s3 + arc_m;
    double k = 0.0;
    if (s >= s1 && s < s2) k = 1.0 / radius_m;
    if (s >= s3 && s < s4) k = -1.0 / radius_m;
    const double s_next = s + v * dt;
    for (int j = 0; j < 2; ++j) {
      const double edge = j == 0 ? s1 : s3, edge_end = j == 0 ? s2 : s4;
      if (s < edge && s_next >= edge) out.arc_begin_s[j] = t;
      if (s < edge_end && s_next >= edge_end) out.arc_end_s[j] = t;
    }
    x += v * dt * std::cos(a);
    y += v * dt * std::sin(a);
    a += k * v * dt;
    s = s_next;
  }
  f << t << "," << x << "," << y << "\n";
  return out;
}

}  // namespace skid
