// The random-plant distribution (docs/plants.md): every draw inside its documented range, the
// ranges covered, and the same plants on every machine for a seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "skid/plant.hpp"

namespace skid {
namespace {

struct Range {
  const char* name;
  double PlantParams::*field;
  double lo, hi;  // for the wheel radius and half track: scale of the nominal value
  bool scaled;
};

const Range kRanges[] = {
    {"wheel_radius_m", &PlantParams::wheel_radius_m, 0.95, 1.05, true},
    {"half_track_m", &PlantParams::half_track_m, 0.95, 1.05, true},
    {"icr_expansion", &PlantParams::icr_expansion, 1.0, 1.8, false},
    {"lateral_slip_gain", &PlantParams::lateral_slip_gain, 0.0, 0.2, false},
    {"longitudinal_slip", &PlantParams::longitudinal_slip, 0.0, 0.05, false},
    {"drive_time_constant_s", &PlantParams::drive_time_constant_s, 0.05, 0.4, false},
    {"drive_dead_zone_rad_s", &PlantParams::drive_dead_zone_rad_s, 0.0, 0.1, false},
    {"vslam_position_noise_m", &PlantParams::vslam_position_noise_m, 0.005, 0.03, false},
    {"vslam_latency_s", &PlantParams::vslam_latency_s, 0.02, 0.15, false},
    {"vslam_dropout_probability", &PlantParams::vslam_dropout_probability, 0.0, 0.15, false},
};

TEST(RandomPlant, EveryDrawIsValidInsideItsRangeAndTheRangesAreCovered) {
  const PlantParams nominal;
  constexpr int kN = 2000;
  for (const Range& r : kRanges) {
    const double scale = r.scaled ? nominal.*r.field : 1.0;
    double lo = 1e300, hi = -1e300, sum = 0.0;
    for (int k = 0; k < kN; ++k) {
      const PlantParams p = random_plant(nominal, 7, k);
      std::string error;
      ASSERT_TRUE(p.IsValid(&error)) << k << ": " << error;
      const double v = p.*r.field / scale;
      ASSERT_GE(v, r.lo) << r.name << " plant " << k;
      ASSERT_LE(v, r.hi) << r.name << " plant " << k;
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      sum += v;
    }
    // Uniform: over 2000 draws the extremes come within 1 % of the range's ends (a gap of
    // 1 % is left with probability 0.99^2000 ~ 2e-9) and the mean within 5 % of the middle
    // (its standard deviation is 0.65 % of the range).
    const double width = r.hi - r.lo;
    EXPECT_LT(lo, r.lo + 0.01 * width) << r.name;
    EXPECT_GT(hi, r.hi - 0.01 * width) << r.name;
    EXPECT_NEAR(sum / kN, 0.5 * (r.lo + r.hi), 0.05 * width) << r.name;
  }
}

TEST(RandomPlant, PlantKDependsOnlyOnSeedAndIndex) {
  const PlantParams nominal;
  const PlantParams a = random_plant(nominal, 1, 5), b = random_plant(nominal, 1, 5);
  EXPECT_EQ(a.icr_expansion, b.icr_expansion);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_NE(random_plant(nominal, 1, 4).icr_expansion, a.icr_expansion);
  EXPECT_NE(random_plant(nominal, 2, 5).icr_expansion, a.icr_expansion);
  // Fields outside the distribution keep the nominal values.
  PlantParams n2 = nominal;
  n2.vel_kp = 3.5;
  EXPECT_EQ(random_plant(n2, 1, 5).vel_kp, 3.5);
  EXPECT_EQ(random_plant(n2, 1, 5).icr_expansion, a.icr_expansion);
}

// The suite's plants are the same on every machine and compiler: SplitMix64 and the 53-bit
// transform are exact integer / power-of-two arithmetic, the scaling one multiply-add. Values of
// plant 0 and 19 of seed 1 (the suite's first and last), printed by this test on x86-64 GCC 12.
TEST(RandomPlant, SeedOneIsTheSameEverywhere) {
  const PlantParams nominal;
  for (int k : {0, 19}) {
    const PlantParams p = random_plant(nominal, 1, k);
    std::printf("plant %d: r %.17g c %.17g chi %.17g lat %.17g long %.17g tau %.17g dz %.17g "
                "noise %.17g delay %.17g drop %.17g seed %llu\n",
                k, p.wheel_radius_m, p.half_track_m, p.icr_expansion, p.lateral_slip_gain,
                p.longitudinal_slip, p.drive_time_constant_s, p.drive_dead_zone_rad_s,
                p.vslam_position_noise_m, p.vslam_latency_s, p.vslam_dropout_probability,
                static_cast<unsigned long long>(p.seed));
  }
  const PlantParams p0 = random_plant(nominal, 1, 0);
  EXPECT_DOUBLE_EQ(p0.icr_expansion, 1.4939219079322055);
  EXPECT_DOUBLE_EQ(p0.drive_time_constant_s, 0.16988001994134994);
  EXPECT_EQ(p0.seed, 10815814003770532616ULL);
  const PlantParams p19 = random_plant(nominal, 1, 19);
  EXPECT_DOUBLE_EQ(p19.wheel_radius_m, 0.50857271733728249);
  EXPECT_DOUBLE_EQ(p19.vslam_dropout_probability, 0.11934256371365679);
}

}  // namespace
}  // namespace skid
