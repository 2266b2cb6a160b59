// One DECEL step against the ramp's rule (docs/safety.md, "Rate limit"), one definition for the
// suites that watch a DECEL: from the last command `prev`, over dt_s, no wheel moves away from 0
// or past it, none by more than decel_rad_s2 * dt_s, the faster one by exactly that or to 0 (so
// both are at rest no later than the faster one at decel_rad_s2), and the ratio of the wheels,
// the arc, is kept. Header-only.
#pragma once
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "skid/types.hpp"

namespace skid {

inline void expect_decel_step(const WheelSpeeds& prev, const WheelSpeeds& cmd, double decel_rad_s2,
                              double dt_s) {
  const double step = decel_rad_s2 * dt_s;
  const int fast = std::abs(prev(0)) >= std::abs(prev(1)) ? 0 : 1;
  for (int i = 0; i < 2; ++i) {
    EXPECT_LE(std::abs(cmd(i)), std::abs(prev(i)) + 1e-12) << "side " << i << " from " << prev(i);
    EXPECT_GE(cmd(i) * prev(i), 0.0) << "side " << i << " crossed 0 from " << prev(i);
    EXPECT_LE(std::abs(cmd(i) - prev(i)), step + 1e-12) << "side " << i << " from " << prev(i);
  }
  EXPECT_NEAR(std::abs(cmd(fast)), std::max(0.0, std::abs(prev(fast)) - step), 1e-12)
      << "the faster side " << fast << " from " << prev(fast);
  EXPECT_NEAR(cmd(0) * prev(1), cmd(1) * prev(0), 1e-12) << "the ratio of the wheels";
}

}  // namespace skid
