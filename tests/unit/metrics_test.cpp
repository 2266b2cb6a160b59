#include "skid/metrics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <vector>

using skid::ErrorStats;
using skid::LatencyHistogram;

TEST(ErrorStats, MatchesDirectFormulas) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> d(0.0, 0.2);
  ErrorStats s;
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i) {
    v.push_back(d(rng));
    s.add(v.back());
  }
  double sum = 0, sq = 0;
  for (double e : v) sum += e, sq += e * e;
  EXPECT_EQ(s.count(), 1000);
  EXPECT_NEAR(s.avg(), sum / 1000, 1e-12);
  EXPECT_NEAR(s.rms(), std::sqrt(sq / 1000), 1e-12);
  EXPECT_DOUBLE_EQ(s.max(), *std::max_element(v.begin(), v.end()));
}

TEST(ErrorStats, EmptyIsZero) {
  ErrorStats s;
  EXPECT_EQ(s.avg(), 0.0);
  EXPECT_EQ(s.rms(), 0.0);
}

TEST(LatencyHistogram, PercentilesWithinOneBinOfSortedSamples) {
  std::mt19937 rng(11);
  std::lognormal_distribution<double> d(4.0, 0.5);  // ~55 us median
  LatencyHistogram h(5000);
  std::vector<double> v;
  for (int i = 0; i < 20000; ++i) {
    v.push_back(d(rng));
    h.add(v.back());
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = v[static_cast<size_t>(std::ceil(q * v.size())) - 1];
    EXPECT_NEAR(h.percentile(q), exact, 1.0) << "q=" << q;
  }
  EXPECT_DOUBLE_EQ(h.max_us(), v.back());
  const double under = static_cast<double>(std::count_if(v.begin(), v.end(),
                                                         [](double x) { return x < 60.0; }));
  EXPECT_NEAR(h.share_under(60.0), under / v.size(), 1e-12);
}

TEST(LatencyHistogram, OverflowKeepsExactMaxAndCounts) {
  LatencyHistogram h(100);
  h.add(10);
  h.add(250000.5);
  EXPECT_EQ(h.count(), 2);
  EXPECT_DOUBLE_EQ(h.max_us(), 250000.5);
  EXPECT_DOUBLE_EQ(h.percentile(1.0), 250000.5);
  EXPECT_DOUBLE_EQ(h.share_under(1000.0), 0.5);
  h.add(std::nan(""));  // counted as zero, never lost
  EXPECT_EQ(h.count(), 3);
}

TEST(LatencyHistogram, CdfCsvIsMonotoneAndEndsAtOne) {
  LatencyHistogram h(1000);
  for (int i = 0; i < 100; ++i) h.add(i * 3.3);
  std::istringstream in(h.cdf_csv());
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_us,share_faster");
  double last_t = -1, last_s = 0;
  while (std::getline(in, line)) {
    double t, s;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf", &t, &s), 2);
    EXPECT_GT(t, last_t);
    EXPECT_GE(s, last_s);
    last_t = t, last_s = s;
  }
  EXPECT_NEAR(last_s, 1.0, 1e-12);
}
