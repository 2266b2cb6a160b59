// The one wording of a bad parameter (skid/check.hpp).
#include "skid/check.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace skid {
namespace {

TEST(Check, NumbersPrintShortInGStyle) {
  EXPECT_EQ(number_text(1e-9), "1e-09");  // std::to_string would print 0.000000
  EXPECT_EQ(number_text(1e308), "1e+308");  // not 309 digits
  EXPECT_EQ(number_text(std::nan("")), "nan");
  EXPECT_EQ(number_text(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(number_text(0.05), "0.05");
  EXPECT_EQ(number_text(70000), "70000");
}

TEST(Check, MessageNamesKeyRuleAndValue) {
  std::string e;
  {
    Check c("solver", &e);
    EXPECT_FALSE(c.range("tol", 1e-9, 1e-6, 1.0));
    EXPECT_EQ(e, "solver.tol: must be in [1e-06, 1], got 1e-09");
  }
  {
    Check c("plant", &e);
    EXPECT_FALSE(c.range("loop_rate_hz", 1e308, 0.0, 1e6, /*lo_open=*/true));
    EXPECT_EQ(e, "plant.loop_rate_hz: must be in (0, 1000000], got 1e+308");
  }
  {
    Check c("ocp", &e);
    EXPECT_FALSE(c.positive("stage_dt_s", std::nan("")));
    EXPECT_EQ(e, "ocp.stage_dt_s: must be finite and > 0, got nan");
  }
  {
    Check c("ocp", &e);
    EXPECT_FALSE(c.int_range("horizon", LLONG_MAX, 2, 10000));
    EXPECT_EQ(e, "ocp.horizon: must be in [2, 10000], got 9223372036854775807");
  }
  {
    Check c("", &e);  // no prefix: the key as given
    EXPECT_FALSE(c.at_least("max_consecutive_failures", -2147483648LL, 1));
    EXPECT_EQ(e, "max_consecutive_failures: must be >= 1, got -2147483648");
  }
  {
    Check c("daemon", &e);
    EXPECT_FALSE(c.require_text("bind_address", false, "an IPv4 address", "'localhost'"));
    EXPECT_EQ(e, "daemon.bind_address: must be an IPv4 address, got 'localhost'");
  }
}

TEST(Check, FirstFailureSticksUnlessAllAreAsked) {
  std::string e = "stale";
  Check ok("x", &e);
  EXPECT_TRUE(ok.positive("a", 1.0));
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(e, "");  // cleared: a valid set leaves no message behind

  Check first("x", &e);
  first.positive("a", -1.0);
  first.positive("b", -2.0);
  EXPECT_FALSE(first.ok());
  EXPECT_EQ(e, "x.a: must be finite and > 0, got -1");

  Check all("x", &e, Check::Report::kAll);
  all.positive("a", -1.0);
  all.non_negative("b", -2.0);
  EXPECT_EQ(e, "x.a: must be finite and > 0, got -1; x.b: must be finite and >= 0, got -2");

  Check null_error("x");  // no message wanted
  EXPECT_FALSE(null_error.finite("a", INFINITY));
  EXPECT_FALSE(null_error.ok());
}

TEST(Check, VectorsAndNestedParts) {
  std::string e;
  Check v("ocp", &e);
  const std::vector<double> q = {1.0, -0.5, 2.0};
  EXPECT_FALSE(v.each_non_negative("q_pose", q));
  EXPECT_EQ(e, "ocp.q_pose[1]: must be finite and >= 0, got -0.5");

  Check n("daemon", &e);
  EXPECT_FALSE(n.adopt(false, "limits.max_abs_position_m: must be finite and > 0, got 0"));
  EXPECT_EQ(e, "daemon.limits.max_abs_position_m: must be finite and > 0, got 0");
  Check good("daemon", &e);
  EXPECT_TRUE(good.adopt(true, "ignored"));
  EXPECT_EQ(e, "");
}

}  // namespace
}  // namespace skid
