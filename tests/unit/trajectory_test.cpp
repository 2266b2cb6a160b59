// Reference trajectories: analytic rates, geometry, time warp, file loading and errors, and the
// feed-forward wheel-speed / wheel-acceleration bounds of the defaults.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <unistd.h>

#include "skid/model.hpp"  // PlatformParams defaults only (header, no link dependency)
#include "skid/trajectory.hpp"
#include "skid/trajectory_file.hpp"

namespace skid {
namespace {

// Central finite difference of the pose, unwrapping alpha (it is continuous anyway).
Vec3 fd_rate(const Trajectory& tr, double t, double h) {
  const Pose a = tr.sample(t - h).pose, b = tr.sample(t + h).pose;
  return (b - a) / (2.0 * h);
}

// Feed-forward wheel speeds of the default platform: wR, wL = (v +- c w) / r.
WheelSpeeds ff_wheels(const ReferenceSample& s) {
  const PlatformParams p;
  return WheelSpeeds((s.speed_mps + p.half_track_m * s.yaw_rate_radps) / p.wheel_radius_m,
                     (s.speed_mps - p.half_track_m * s.yaw_rate_radps) / p.wheel_radius_m);
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "skid_traj_" + std::to_string(::getpid()) + "_" + name;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = temp_path(name);
  std::ofstream out(path);
  out << text;
  return path;
}

struct Named {
  std::string label;
  std::shared_ptr<Trajectory> tr;
  double ramp_s;
};

std::vector<Named> analytic_defaults() {
  std::vector<Named> out;
  for (const char* n : {"circle", "lemniscate", "multi-lemniscate"}) {
    std::string err;
    std::shared_ptr<Trajectory> tr = make_trajectory(n, &err);
    EXPECT_TRUE(tr) << n << ": " << err;
    out.push_back({n, tr, n == std::string("circle") ? CircleParams{}.ramp_s
                                                     : LemniscateParams{}.ramp_s});
  }
  return out;
}

// Sample times covering the whole trajectory, dense in the ramps, plus a margin outside.
std::vector<double> sample_times(double duration, double ramp, double dt) {
  std::vector<double> ts;
  for (double t = -2.0; t <= duration + 2.0; t += dt) ts.push_back(t);
  for (double t = 0.0; t <= ramp; t += 0.01) {
    ts.push_back(t);
    ts.push_back(duration - t);
  }
  return ts;
}

TEST(Trajectory, RatesMatchFiniteDifferencesOfPose) {
  for (const auto& n : analytic_defaults()) {
    const double h = 1e-4;
    double worst = 0.0;
    for (double t : sample_times(n.tr->duration_s(), n.ramp_s, 0.37)) {
      const Vec3 err = n.tr->sample(t).rate - fd_rate(*n.tr, t, h);
      worst = std::max(worst, err.cwiseAbs().maxCoeff());
    }
    // FD truncation ~h^2 * |x'''| (< 1e-9 here) and rounding ~1e-16 * 10 m / h (1e-11).
    EXPECT_LT(worst, 1e-7) << n.label;
  }
}

TEST(Trajectory, SpeedAndYawRateConsistentWithRate) {
  for (const auto& n : analytic_defaults()) {
    for (double t : sample_times(n.tr->duration_s(), n.ramp_s, 0.5)) {
      const ReferenceSample s = n.tr->sample(t);
      const double a = s.pose(2);
      // Heading is the direction of motion: no lateral velocity, non-negative speed.
      EXPECT_NEAR(s.rate(0), s.speed_mps * std::cos(a), 1e-12) << n.label << " t=" << t;
      EXPECT_NEAR(s.rate(1), s.speed_mps * std::sin(a), 1e-12) << n.label << " t=" << t;
      EXPECT_GE(s.speed_mps, 0.0) << n.label << " t=" << t;
      EXPECT_EQ(s.yaw_rate_radps, s.rate(2));
      // Against an independent reference: central differences of the pose.
      const double h = 1e-4;
      if (t - h < 0.0 || t + h > n.tr->duration_s()) continue;
      const Pose p0 = n.tr->sample(t - h).pose, p1 = n.tr->sample(t + h).pose;
      EXPECT_NEAR(s.yaw_rate_radps, wrap_angle(p1(2) - p0(2)) / (2 * h), 1e-6) << n.label << " t=" << t;
      EXPECT_NEAR(s.speed_mps, (p1.head<2>() - p0.head<2>()).norm() / (2 * h), 1e-6) << n.label << " t=" << t;
    }
  }
}

TEST(Trajectory, HeadingContinuousAndTangentAtRest) {
  for (const auto& n : analytic_defaults()) {
    const double dt = 0.05;
    double prev = n.tr->sample(-1.0).pose(2);
    double max_step = 0.0, max_yaw_rate = 0.0;
    for (double t = -1.0; t <= n.tr->duration_s() + 1.0; t += dt) {
      const ReferenceSample s = n.tr->sample(t);
      max_step = std::max(max_step, std::abs(s.pose(2) - prev));
      max_yaw_rate = std::max(max_yaw_rate, std::abs(s.yaw_rate_radps));
      prev = s.pose(2);
    }
    // No 2 pi jumps: each step moves alpha by at most (peak yaw rate) * dt.
    EXPECT_GT(max_yaw_rate, 0.01) << n.label;
    EXPECT_LE(max_step, max_yaw_rate * dt * (1.0 + 1e-6)) << n.label;
  }
  // At rest the heading is the analytic tangent: lemniscate at the origin along (A, 2B).
  const LemniscateParams lp;
  auto lem = make_lemniscate(lp);
  EXPECT_NEAR(lem->sample(0.0).pose(2), std::atan2(2.0 * lp.half_width_m, lp.half_length_m),
              1e-12);
  EXPECT_NEAR(lem->sample(lem->duration_s()).pose(2), lem->sample(0.0).pose(2), 1e-9);
  // The circle ends one full turn later (unwrapped, not wrapped back to 0).
  auto circ = make_circle(CircleParams{});
  EXPECT_NEAR(circ->sample(circ->duration_s()).pose(2), 2.0 * M_PI, 1e-9);
}

TEST(Trajectory, HoldsStartAndEndAtRest) {
  for (const auto& n : analytic_defaults()) {
    const double d = n.tr->duration_s();
    for (double t : {-100.0, -1e-3, 0.0}) {
      const ReferenceSample s = n.tr->sample(t);
      EXPECT_LT((s.pose - n.tr->sample(0.0).pose).norm(), 1e-12) << n.label;
      EXPECT_EQ(s.rate.norm(), 0.0) << n.label;
      EXPECT_EQ(s.speed_mps, 0.0) << n.label;
    }
    for (double t : {d, d + 1e-3, d + 100.0}) {
      const ReferenceSample s = n.tr->sample(t);
      EXPECT_LT((s.pose - n.tr->sample(d).pose).norm(), 1e-12) << n.label;
      EXPECT_EQ(s.rate.norm(), 0.0) << n.label;
    }
    // Both analytic curves start and end at the origin.
    EXPECT_LT(n.tr->sample(0.0).pose.head<2>().norm(), 1e-9) << n.label;
    EXPECT_LT(n.tr->sample(d).pose.head<2>().norm(), 1e-9) << n.label;
    // Ramp is smooth: speed starts at 0 and grows continuously.
    EXPECT_LT(n.tr->sample(0.01).speed_mps, 1e-4) << n.label;
    EXPECT_GT(n.tr->sample(n.ramp_s + 1.0).speed_mps, 0.1) << n.label;
  }
}

TEST(Trajectory, DurationsIncludeTheRamp) {
  const CircleParams cp;
  const LemniscateParams lp;
  // Each ramp covers half its length in path parameter, so duration = path time + one ramp.
  EXPECT_NEAR(make_circle(cp)->duration_s(), M_PI * cp.diameter_m / cp.speed_mps + cp.ramp_s,
              1e-9);
  EXPECT_NEAR(make_lemniscate(lp)->duration_s(), lp.period_s + lp.ramp_s, 1e-9);
  std::string err;
  auto multi = make_trajectory("multi-lemniscate", &err);
  ASSERT_TRUE(multi) << err;
  EXPECT_EQ(multi->name(), "multi-lemniscate");
  EXPECT_NEAR(multi->duration_s(), 3.0 * lp.period_s + lp.ramp_s, 1e-9);
  // Path length = integral of speed: the warp must not lose or add path.
  auto circ = make_circle(cp);
  double length = 0.0;
  const double dt = 0.01;
  for (double t = 0.5 * dt; t < circ->duration_s(); t += dt) length += circ->sample(t).speed_mps * dt;
  EXPECT_NEAR(length, M_PI * cp.diameter_m, 1e-3);
  // A ramp longer than the path shrinks to fit instead of running backwards.
  CircleParams tiny = cp;
  tiny.laps = 0.01;
  tiny.ramp_s = 100.0;
  auto t2 = make_circle(tiny);
  for (double t = 0.0; t < t2->duration_s(); t += 0.1) EXPECT_GE(t2->sample(t).speed_mps, 0.0);
  EXPECT_NEAR(t2->sample(t2->duration_s()).pose(2), 2.0 * M_PI * tiny.laps, 1e-9);
}

TEST(Trajectory, CircleRadiusAndStart) {
  const CircleParams cp;
  auto c = make_circle(cp);
  const double r = 0.5 * cp.diameter_m;
  double rmin = 1e9, rmax = 0.0;
  for (double t = 0.0; t <= c->duration_s(); t += 0.1) {
    const double d = (c->sample(t).pose.head<2>() - cp.center_m).norm();
    rmin = std::min(rmin, d);
    rmax = std::max(rmax, d);
  }
  EXPECT_NEAR(rmin, r, 1e-9);
  EXPECT_NEAR(rmax, r, 1e-9);
  EXPECT_NEAR(c->sample(0.0).pose(2), 0.0, 1e-12);  // heading +x at the origin
  // Turning left at constant speed outside the ramps.
  const ReferenceSample mid = c->sample(0.5 * c->duration_s());
  EXPECT_NEAR(mid.speed_mps, cp.speed_mps, 1e-12);
  EXPECT_NEAR(mid.yaw_rate_radps, cp.speed_mps / r, 1e-12);
}

TEST(Trajectory, LemniscateExtents) {
  const LemniscateParams lp;
  auto l = make_lemniscate(lp);
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
  for (double t = 0.0; t <= l->duration_s(); t += 0.01) {
    const Pose p = l->sample(t).pose;
    xmin = std::min(xmin, p(0));
    xmax = std::max(xmax, p(0));
    ymin = std::min(ymin, p(1));
    ymax = std::max(ymax, p(1));
  }
  // 19 x 10 m; sampling at 0.01 s misses an extremum by < 1e-6 m.
  EXPECT_NEAR(xmax - xmin, 19.0, 1e-5);
  EXPECT_NEAR(ymax - ymin, 10.0, 1e-5);
  EXPECT_NEAR(xmax, 9.5, 1e-5);
  EXPECT_NEAR(ymin, -5.0, 1e-5);
}

// Wheel speeds inside [0.1, 0.8] rad/s outside the ramps and |wheel acceleration| <= 0.2 rad/s^2
// everywhere, for the default platform. Acceleration by central differences of the feed-forward.
TEST(Trajectory, DefaultsKeepFeedForwardWheelSpeedsInBounds) {
  for (const auto& n : analytic_defaults()) {
    const double d = n.tr->duration_s();
    double wmin = 1e9, wmax = -1e9, amax = 0.0, vmax = 0.0;
    const double h = 1e-3;
    for (double t : sample_times(d, n.ramp_s, 0.05)) {
      const ReferenceSample s = n.tr->sample(t);
      const WheelSpeeds w = ff_wheels(s);
      vmax = std::max(vmax, s.speed_mps);
      if (t >= n.ramp_s && t <= d - n.ramp_s) {
        wmin = std::min(wmin, w.minCoeff());
        wmax = std::max(wmax, w.maxCoeff());
      }
      const WheelSpeeds acc =
          (ff_wheels(n.tr->sample(t + h)) - ff_wheels(n.tr->sample(t - h))) / (2.0 * h);
      amax = std::max(amax, acc.cwiseAbs().maxCoeff());
    }
    std::cout << std::fixed << std::setprecision(4) << "[measured] " << n.label
              << ": duration " << d << " s, peak speed " << vmax << " m/s, wheel speed outside "
              << "ramps [" << wmin << ", " << wmax << "] rad/s, peak |wheel accel| " << amax
              << " rad/s^2\n" << std::defaultfloat;
    EXPECT_GE(wmin, 0.1) << n.label;
    EXPECT_LE(wmax, 0.8) << n.label;
    EXPECT_LE(amax, 0.2) << n.label;
  }
}

TEST(Trajectory, InvalidParametersThrow) {
  CircleParams c;
  c.speed_mps = 0.0;
  EXPECT_THROW(make_circle(c), std::invalid_argument);
  c = CircleParams{};
  c.diameter_m = std::nan("");
  EXPECT_THROW(make_circle(c), std::invalid_argument);
  LemniscateParams l;
  l.laps = 0;
  EXPECT_THROW(make_lemniscate(l), std::invalid_argument);
  l = LemniscateParams{};
  l.period_s = -1.0;
  EXPECT_THROW(make_lemniscate(l), std::invalid_argument);
}

TEST(Trajectory, InvalidParametersNameTheKeyOnce) {
  // The same check (IsValid) rejects at config load and throws when built directly.
  CircleParams c;
  c.speed_mps = 0.0;
  std::string err;
  EXPECT_FALSE(c.IsValid(&err));
  EXPECT_EQ(err, "trajectory.circle.speed_mps: must be finite and > 0, got 0");
  try {
    make_circle(c);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), err);
  }
  TrajectoryConfig t;
  t.lemniscate.laps = 0;
  EXPECT_FALSE(t.IsValid(&err));
  EXPECT_EQ(err, "trajectory.lemniscate.laps: must be in [1, 1000000], got 0");
  EXPECT_EQ(make_trajectory(t, &err), nullptr);
  EXPECT_EQ(err, "trajectory.lemniscate.laps: must be in [1, 1000000], got 0");
  t = TrajectoryConfig{};
  t.name = "";
  EXPECT_FALSE(t.IsValid(&err));
  EXPECT_EQ(err,
            "trajectory.name: must be circle, lemniscate, multi-lemniscate or a file path, got ''");
}

TEST(TrajectoryRegistry, EveryNameBuildsAndExtends) {
  ASSERT_EQ(trajectory_type_names(), "circle | lemniscate | multi-lemniscate");
  for (const TrajectoryType& type : trajectory_types()) {
    ASSERT_EQ(find_trajectory_type(type.name), &type);
    std::string err;
    TrajectoryConfig t;
    t.name = type.name;
    auto tr = make_trajectory(t, &err);
    ASSERT_NE(tr, nullptr) << type.name << ": " << err;
    EXPECT_EQ(tr->name(), type.name);
    // extend: lasts at least the asked duration (and never shortens).
    const double want_s = 3.0 * tr->duration_s();
    type.extend(&t, want_s);
    auto longer = make_trajectory(t, &err);
    ASSERT_NE(longer, nullptr) << err;
    EXPECT_GE(longer->duration_s(), want_s) << type.name;
    type.extend(&t, 1.0);
    EXPECT_EQ(make_trajectory(t, &err)->duration_s(), longer->duration_s()) << type.name;
  }
}

TEST(TrajectoryRegistry, UnknownNameListsTheBuiltInNames) {
  EXPECT_EQ(find_trajectory_type("spiral"), nullptr);
  std::string err;
  EXPECT_EQ(make_trajectory("spiral", &err), nullptr);  // neither a built-in nor a file
  EXPECT_NE(err.find("spiral"), std::string::npos) << err;
  EXPECT_NE(err.find("circle | lemniscate | multi-lemniscate"), std::string::npos) << err;
}

// ---- files -------------------------------------------------------------------------------

enum class Fmt { kCsv, kCsvAlpha, kTum };

// Writes `truth` sampled every dt_s over its duration; TUM gets a large time offset and a yaw
// quaternion, the alpha CSV gets alpha wrapped to (-pi, pi] (the loader must unwrap it).
constexpr Fmt kFormats[] = {Fmt::kCsv, Fmt::kCsvAlpha, Fmt::kTum};

// A file's header, then one row per pose in the format.
void write_header(Fmt fmt, std::ostream& o) {
  o << std::setprecision(17);
  if (fmt == Fmt::kCsv) o << "t,x,y\n";
  if (fmt == Fmt::kCsvAlpha) o << "# a comment before the header\nt,x,y,alpha\n";
  if (fmt == Fmt::kTum) o << "# timestamp tx ty tz qx qy qz qw\n";
}
void write_row(Fmt fmt, double t, const Pose& p, std::ostream& o) {
  if (fmt == Fmt::kTum) {
    o << t << " " << p(0) << " " << p(1) << " 0.3 0 0 " << std::sin(0.5 * p(2)) << " "
      << std::cos(0.5 * p(2)) << "\n";
  } else {
    o << t << "," << p(0) << "," << p(1);
    if (fmt == Fmt::kCsvAlpha) o << "," << wrap_angle(p(2));
    o << "\n";
  }
}

std::string write_sampled(const Trajectory& truth, double dt_s, Fmt fmt, const std::string& name) {
  std::ostringstream o;
  write_header(fmt, o);
  const double t_offset = fmt == Fmt::kTum ? 1.7e9 : 5.0;  // loader shifts to t = 0
  const int n = static_cast<int>(std::round(truth.duration_s() / dt_s));
  for (int i = 0; i <= n; ++i) {
    const double t = i * truth.duration_s() / n;
    write_row(fmt, t + t_offset, truth.sample(t).pose, o);
  }
  return write_file(name, o.str());
}

void expect_round_trip(const Trajectory& truth, Fmt fmt, const std::string& name) {
  const std::string path = write_sampled(truth, 0.5, fmt, name);
  std::string err;
  auto loaded = load_trajectory_file(path, &err);
  ASSERT_TRUE(loaded) << err;
  EXPECT_EQ(loaded->name(), path);
  EXPECT_NEAR(loaded->duration_s(), truth.duration_s(), 1e-6);
  double pos_err = 0.0, rate_err = 0.0, yaw_rate_err = 0.0, head_err = 0.0, fd_err = 0.0;
  for (double t = 0.13; t < truth.duration_s(); t += 0.31) {  // off the knots
    const ReferenceSample a = loaded->sample(t), b = truth.sample(t);
    pos_err = std::max(pos_err, (a.pose.head<2>() - b.pose.head<2>()).norm());
    rate_err = std::max(rate_err, (a.rate.head<2>() - b.rate.head<2>()).norm());
    if (b.speed_mps > 0.01) {  // heading from motion needs motion
      head_err = std::max(head_err, std::abs(a.pose(2) - b.pose(2)));
      yaw_rate_err = std::max(yaw_rate_err, std::abs(a.rate(2) - b.rate(2)));
      EXPECT_NEAR(a.speed_mps, b.speed_mps, 1e-4) << name << " t=" << t;
    }
    if (t > 0.01 && t < truth.duration_s() - 0.01)
      fd_err = std::max(fd_err, (a.rate - fd_rate(*loaded, t, 1e-5)).cwiseAbs().maxCoeff());
  }
  std::cout << std::scientific << std::setprecision(2) << "[measured] round trip " << name
            << ": max error position " << pos_err << " m, xy rate " << rate_err << " m/s, yaw rate "
            << yaw_rate_err << " rad/s, heading " << head_err << " rad\n"
            << std::defaultfloat;
  // Samples every 0.5 s of a smooth curve: positions and xy rates far below a millimetre (per s).
  // A yaw rate from the direction of motion, (x'y'' - y'x'') / v^2, amplifies the spline's
  // acceleration error by 1/v in the ramps (compared down to v = 0.01 m/s): about 6e-4 rad/s.
  EXPECT_LT(pos_err, 1e-5) << name;
  EXPECT_LT(rate_err, 1e-4) << name;
  EXPECT_LT(yaw_rate_err, 2e-3) << name;
  EXPECT_LT(head_err, 1e-3) << name;
  EXPECT_LT(fd_err, 1e-6) << name;  // spline rates are analytic derivatives
  // Outside the file: at rest.
  EXPECT_EQ(loaded->sample(-1.0).rate.norm(), 0.0);
  EXPECT_EQ(loaded->sample(loaded->duration_s() + 1.0).rate.norm(), 0.0);
  EXPECT_LT((loaded->sample(-1.0).pose.head<2>() - truth.sample(0.0).pose.head<2>()).norm(), 1e-9);
  std::remove(path.c_str());
}

TEST(TrajectoryFile, RoundTripCsvXY) {
  expect_round_trip(*make_lemniscate(LemniscateParams{}), Fmt::kCsv, "lem.csv");
  expect_round_trip(*make_circle(CircleParams{}), Fmt::kCsv, "circ.csv");
}

TEST(TrajectoryFile, RoundTripCsvWithAlphaUnwraps) {
  expect_round_trip(*make_circle(CircleParams{}), Fmt::kCsvAlpha, "circ_alpha.csv");
  // Full turn, though the file's alpha wraps at pi.
  const std::string path = write_sampled(*make_circle(CircleParams{}), 0.5, Fmt::kCsvAlpha, "c2.csv");
  std::string err;
  auto loaded = load_trajectory_file(path, &err);
  ASSERT_TRUE(loaded) << err;
  EXPECT_NEAR(loaded->sample(loaded->duration_s()).pose(2), 2.0 * M_PI, 1e-9);
}

TEST(TrajectoryFile, RoundTripTum) {
  LemniscateParams lp;
  lp.laps = 2;
  expect_round_trip(*make_lemniscate(lp), Fmt::kTum, "lem.tum");
}

TEST(TrajectoryFile, HeadingFromMotionHeldAtRestAndReversing) {
  // Moves +y, stops for a while, moves +y again: the spline overshoots around the stop (moves
  // backwards briefly) but the heading stays pi/2 and the signed speed goes negative instead.
  const std::string path =
      write_file("rest.csv", "t,x,y\n0,0,0\n1,0,1\n2,0,2\n3,0,2\n4,0,2\n5,0,2\n6,0,3\n7,0,4\n");
  std::string err;
  auto tr = load_trajectory_file(path, &err);
  ASSERT_TRUE(tr) << err;
  double vmin = 1e9;
  for (double t = 0.0; t <= tr->duration_s(); t += 0.05) {
    const ReferenceSample s = tr->sample(t);
    EXPECT_NEAR(s.pose(2), M_PI / 2, 1e-9) << "t=" << t;
    EXPECT_NEAR(s.speed_mps, s.rate(1), 1e-12) << "t=" << t;
    vmin = std::min(vmin, s.speed_mps);
  }
  EXPECT_LT(vmin, 0.0);  // the overshoot exists, so the reversal case was exercised
  // A path that drives +x and then backs up keeps heading 0 with negative speed.
  const std::string back =
      write_file("back_up.csv", "t,x,y\n0,0,0\n1,1,0\n2,2,0\n3,2.5,0\n4,2,0\n5,1,0\n");
  auto tb = load_trajectory_file(back, &err);
  ASSERT_TRUE(tb) << err;
  EXPECT_NEAR(tb->sample(1.0).pose(2), 0.0, 1e-12);
  EXPECT_NEAR(tb->sample(4.5).pose(2), 0.0, 1e-12);
  EXPECT_LT(tb->sample(4.5).speed_mps, -0.5);
  std::remove(path.c_str());
  std::remove(back.c_str());
}

// ---- heading at rest -----------------------------------------------------------------------

// A logged path as a real vehicle writes it: `rest_s` at standstill (repeated rows), then each
// segment is a straight move of length_m along heading_rad with a smoothstep speed profile (from
// rest to rest, as a ramped start does), with rest_s of standstill after it. Rows every dt_s.
struct Segment {
  double heading_rad, length_m, duration_s;
};
std::string write_ramped(const std::vector<Segment>& segs, double rest_s, Fmt fmt,
                         const std::string& name, double dt_s = 0.1) {
  std::ostringstream o;
  o << std::setprecision(17);
  if (fmt == Fmt::kCsv) o << "t,x,y\n";
  double t = 0.0;
  Vec2 p(3.0, -2.0);
  auto row = [&](const Vec2& q) {
    // TUM with an identity quaternion: a position-only log (no orientation measured).
    if (fmt == Fmt::kTum)
      o << t + 1.7e9 << " " << q(0) << " " << q(1) << " 0 0 0 0 1\n";
    else
      o << t << "," << q(0) << "," << q(1) << "\n";
    t += dt_s;
  };
  auto rest = [&] {
    for (int i = 0; i < static_cast<int>(std::round(rest_s / dt_s)); ++i) row(p);
  };
  rest();
  for (const Segment& s : segs) {
    const Vec2 dir(std::cos(s.heading_rad), std::sin(s.heading_rad));
    const int n = static_cast<int>(std::round(s.duration_s / dt_s));
    for (int i = 0; i < n; ++i) {
      const double u = static_cast<double>(i) / n;
      row(p + dir * s.length_m * u * u * (3.0 - 2.0 * u));
    }
    p += dir * s.length_m;
    rest();
  }
  row(p);
  return write_file(name, o.str());
}

double angle_error(double a, double b) { return std::abs(wrap_angle(a - b)); }

TEST(TrajectoryHeadingAtRest, RampedStartInEightDirectionsCsvAndTum) {
  for (Fmt fmt : {Fmt::kCsv, Fmt::kTum}) {
    for (int k = 0; k < 8; ++k) {
      const double dir = -M_PI + k * M_PI / 4.0 + 0.1;  // off the axes, covers all octants
      const std::string name = std::string(fmt == Fmt::kCsv ? "ramp" : "ramp_tum") +
                               std::to_string(k) + (fmt == Fmt::kCsv ? ".csv" : ".tum");
      const std::string path = write_ramped({{dir, 10.0, 40.0}}, 2.0, fmt, name);
      std::string err;
      auto tr = load_trajectory_file(path, &err);
      ASSERT_TRUE(tr) << err;
      // The start pose the simulator and the daemon use (sample(0), before any offset), the
      // standstill, the ramp and the stop at the end all head the way the path moves.
      for (double t : {-1.0, 0.0, 1.0, 2.0, 2.05, 3.0, 20.0, 41.0, 41.9, 42.0, 50.0}) {
        EXPECT_LT(angle_error(tr->sample(t).pose(2), dir), 1e-6)
            << name << " t=" << t << " heading " << tr->sample(t).pose(2) << " dir " << dir;
      }
      EXPECT_GT(tr->sample(20.0).speed_mps, 0.0) << name;  // forward, not backing up
      std::remove(path.c_str());
    }
  }
}

TEST(TrajectoryHeadingAtRest, PauseHeadsTheNextMotionAndTheEndTheLast) {
  // Moves at 0.3 rad, stops for 4 s, goes on at 0.3 + 1.0 rad and stops: during the pause the
  // heading is the next motion's, at the end the last motion's.
  const double d1 = 0.3, d2 = 1.3;
  const std::string path =
      write_ramped({{d1, 5.0, 20.0}, {d2, 5.0, 20.0}}, 4.0, Fmt::kCsv, "pause.csv");
  std::string err;
  auto tr = load_trajectory_file(path, &err);
  ASSERT_TRUE(tr) << err;
  EXPECT_LT(angle_error(tr->sample(0.0).pose(2), d1), 1e-6);
  EXPECT_LT(angle_error(tr->sample(14.0).pose(2), d1), 1e-3);  // moving, mid first segment
  for (double t = 24.1; t < 27.9; t += 0.1)                   // the pause [24, 28]
    EXPECT_LT(angle_error(tr->sample(t).pose(2), d2), 1e-6) << "t=" << t;
  EXPECT_LT(angle_error(tr->sample(38.0).pose(2), d2), 1e-3);
  for (double t = 48.1; t <= tr->duration_s() + 1.0; t += 0.1)
    EXPECT_LT(angle_error(tr->sample(t).pose(2), d2), 1e-6) << "t=" << t;
  std::remove(path.c_str());
}

// A path as a real vehicle logs it: positions at 0.1 mm resolution, a start from rest ramped
// over ramp_s onto a circle of radius_m, cruise, and a ramp to rest (docs/references.md,
// "Heading"). Near zero speed the derivative of the spline points wherever the last digit steps;
// the heading from the geometry stays on the circle's tangent through the ramps and the rests.
TEST(TrajectoryHeadingAtRest, LoggedResolutionKeepsTheTangentThroughTheRamps) {
  for (double radius_m : {6.0, 1e9}) {  // a curving start and a straight one
    for (double dir : {0.4, -2.5}) {
      const double v = 0.25, ramp_s = 10.0, cruise_s = 30.0, dt = 0.1;
      const double total_s = 2.0 + ramp_s + cruise_s + ramp_s + 2.0;
      // Arc length: smoothstep speed up, cruise, smoothstep speed down.
      auto arc = [&](double t) {
        t = std::clamp(t - 2.0, 0.0, 2.0 * ramp_s + cruise_s);
        auto ramp_arc = [&](double u) {  // integral of v * smoothstep over [0, u * ramp_s]
          return v * ramp_s * (u * u * u - 0.5 * u * u * u * u);
        };
        if (t < ramp_s) return ramp_arc(t / ramp_s);
        const double a1 = ramp_arc(1.0);
        if (t < ramp_s + cruise_s) return a1 + v * (t - ramp_s);
        return a1 + v * cruise_s + (a1 - ramp_arc(1.0 - (t - ramp_s - cruise_s) / ramp_s));
      };
      auto pose_at = [&](double s) {
        const double th = dir + s / radius_m;
        return Vec3(radius_m * (std::sin(th) - std::sin(dir)),
                    -radius_m * (std::cos(th) - std::cos(dir)), th);
      };
      std::ostringstream o;
      o << "t,x,y\n" << std::fixed;
      for (int i = 0; i * dt <= total_s + 1e-9; ++i) {
        const Vec3 p = pose_at(arc(i * dt));
        o << std::setprecision(1) << i * dt << "," << std::setprecision(4) << p(0) << "," << p(1)
          << "\n";
      }
      const std::string path = write_file("logged.csv", o.str());
      std::string err;
      auto tr = load_trajectory_file(path, &err);
      ASSERT_TRUE(tr) << err;
      double worst = 0.0, worst_t = 0.0;
      for (double t = -1.0; t <= total_s + 1.0; t += 0.05) {
        const double e = angle_error(tr->sample(t).pose(2), pose_at(arc(t))(2));
        if (e > worst) worst = e, worst_t = t;
      }
      std::cout << "[measured] logged path radius " << radius_m << " dir " << dir
                << ": largest heading error " << worst << " rad at t = " << worst_t << " s\n";
      EXPECT_LT(worst, 0.01) << "radius " << radius_m << " dir " << dir << " t " << worst_t;
      std::remove(path.c_str());
    }
  }
}

TEST(TrajectoryHeadingAtRest, TumOrientationIsKeptWhenTheFileHasOne) {
  // A TUM file whose quaternions are not all identity carries a measured heading: used as is.
  const std::string path = write_file(
      "oriented.tum",
      "0 0 0 0 0 0 0.7071067811865476 0.7071067811865476\n1 1 0 0 0 0 0.7071067811865476 "
      "0.7071067811865476\n2 2 0 0 0 0 0.7071067811865476 0.7071067811865476\n3 3 0 0 0 0 "
      "0.7071067811865476 0.7071067811865476\n");
  std::string err;
  auto tr = load_trajectory_file(path, &err);
  ASSERT_TRUE(tr) << err;
  EXPECT_NEAR(tr->sample(0.0).pose(2), M_PI / 2, 1e-9);  // crab-walking as logged
  std::remove(path.c_str());
}

struct BadCase {
  std::string name;
  std::string text;
  std::string expected;  // substring after "<path>"
};

TEST(TrajectoryFile, ErrorsNameFileAndLine) {
  const std::vector<BadCase> cases = {
      {"cols.csv", "t,x,y\n0,0,0\n1,1,0\n2,2\n3,3,0\n", ":4: expected 3 columns, got 2"},
      {"cols4.csv", "t,x,y,alpha\n0,0,0,0\n1,1,0,0,9\n", ":3: expected 4 columns, got 5"},
      {"nan.csv", "t,x,y\n0,0,0\n1,1,nan\n2,2,0\n3,3,0\n", ":3: column 3 ('nan') is not finite"},
      {"inf.csv", "t,x,y\n0,0,0\n1,inf,0\n2,2,0\n3,3,0\n", ":3: column 2 ('inf') is not finite"},
      {"word.csv", "t,x,y\n0,0,0\n1,1,0\n\n2,abc,0\n3,3,0\n", ":5: column 2 ('abc') is not a number"},
      {"junk.csv", "t,x,y\n0,0,0\n1,1.5x,0\n", ":3: column 2 ('1.5x') is not a number"},
      {"time.csv", "t,x,y\n0,0,0\n1,1,0\n1,2,0\n3,3,0\n", ":4: time 1 does not increase"},
      {"back.csv", "t,x,y\n0,0,0\n2,1,0\n1,2,0\n3,3,0\n", ":4: time 1 does not increase"},
      {"header.csv", "# c\ntime,x,y\n0,0,0\n", ":2: expected the CSV header"},
      {"few.csv", "t,x,y\n0,0,0\n1,1,0\n2,2,0\n", ": need at least 4 data rows, got 3"},
      {"empty.csv", "# only a comment\n\n", ": no header and no data"},
      {"tumcols.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 1\n",
       ":3: expected 8 columns, got 7"},
      {"tumq.txt", "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 0\n",
       ":3: quaternion has zero norm"},
      {"tumnan.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 NaN 0 0 0 0 1\n",
       ":3: column 3 ('NaN') is not finite"},
      {"garbage.txt", "hello world\n", ":1: unrecognised format"},
  };
  for (const auto& c : cases) {
    const std::string path = write_file(c.name, c.text);
    std::string err;
    EXPECT_EQ(load_trajectory_file(path, &err), nullptr) << c.name;
    EXPECT_NE(err.find(path + c.expected), std::string::npos)
        << c.name << ": got '" << err << "', want '" << path + c.expected << "'";
    std::remove(path.c_str());
  }
  // The spec's example message, verbatim.
  {
    const std::string path = write_file(
        "traj.csv", "t,x,y\n0,0,0\n1,1,0\n2,2,0\n3,3,0\n4,4,0\n6,5,0\n7,6\n");
    std::string err;
    EXPECT_EQ(load_trajectory_file(path, &err), nullptr);
    EXPECT_EQ(err, path + ":8: expected 3 columns, got 2");
    std::remove(path.c_str());
  }
  // Missing file: names the path, also through make_trajectory; a null error pointer is allowed.
  const std::string missing = temp_path("does_not_exist.csv");
  std::string err;
  EXPECT_EQ(make_trajectory(missing, &err), nullptr);
  EXPECT_NE(err.find(missing), std::string::npos) << err;
  EXPECT_EQ(load_trajectory_file(missing, nullptr), nullptr);
  // A directory is not a file either.
  EXPECT_EQ(load_trajectory_file(::testing::TempDir(), &err), nullptr);
  EXPECT_NE(err.find(::testing::TempDir()), std::string::npos) << err;
}

// Every format rejects a time that does not strictly increase, equal or backwards, on the row
// that has it: "times must strictly increase" (load_trajectory_file in every format).
TEST(TrajectoryFile, EveryFormatRejectsNonIncreasingTime) {
  for (const Fmt fmt : kFormats) {
    for (const double t2 : {1.0, 0.5}) {  // after 0, 1: equal, then backwards
      std::ostringstream header, o;
      write_header(fmt, header);
      const std::string head = header.str();
      o << head << std::setprecision(17);
      const double times[] = {0.0, 1.0, t2, 3.0, 4.0};
      for (int i = 0; i < 5; ++i) write_row(fmt, times[i], Pose(i, 0.1 * i, 0.2 * i), o);
      const std::string path = write_file("order.traj", o.str());
      const long header_lines = std::count(head.begin(), head.end(), '\n');
      std::string err;
      EXPECT_EQ(load_trajectory_file(path, &err), nullptr) << static_cast<int>(fmt) << " t " << t2;
      std::ostringstream want;
      want << path << ":" << header_lines + 3 << ": time " << t2 << " does not increase";
      EXPECT_NE(err.find(want.str()), std::string::npos)
          << static_cast<int>(fmt) << ": got '" << err << "', want '" << want.str() << "'";
      std::remove(path.c_str());
    }
  }
}

TEST(TrajectoryFile, CrlfAndWhitespaceAccepted) {
  const std::string path =
      write_file("crlf.csv", "T, X, Y\r\n0, 0, 0\r\n1, 0.25, 0\r\n2, 0.5, 0\r\n3, 0.75, 0\r\n");
  std::string err;
  auto tr = load_trajectory_file(path, &err);
  ASSERT_TRUE(tr) << err;
  EXPECT_NEAR(tr->sample(1.5).pose(0), 0.375, 1e-12);  // a straight line stays straight
  EXPECT_NEAR(tr->sample(1.5).speed_mps, 0.25, 1e-12);
  EXPECT_NEAR(tr->sample(1.5).pose(2), 0.0, 1e-12);
  std::remove(path.c_str());
}

// The example files shipped in config/trajectories load, move, and keep the feed-forward inside
// the wheel-speed and acceleration bounds.
TEST(TrajectoryFile, ExampleFilesLoadAndStayInBounds) {
  for (const char* f : {"bump.csv", "arc_with_heading.csv", "ellipse.tum"}) {
    const std::string path = std::string(SKID_SOURCE_DIR) + "/config/trajectories/" + f;
    std::string err;
    auto tr = make_trajectory(path, &err);
    ASSERT_TRUE(tr) << err;
    const double d = tr->duration_s();
    EXPECT_GT(d, 30.0) << f;
    double wmax = 0.0, amax = 0.0;
    const double h = 1e-3;
    // From 2h: sample(0) is held at rest while the spline may start moving (a step, not an
    // acceleration).
    for (double t = 2.0 * h; t < d - 2.0 * h; t += 0.05) {
      wmax = std::max(wmax, ff_wheels(tr->sample(t)).cwiseAbs().maxCoeff());
      const WheelSpeeds acc =
          (ff_wheels(tr->sample(t + h)) - ff_wheels(tr->sample(t - h))) / (2.0 * h);
      amax = std::max(amax, acc.cwiseAbs().maxCoeff());
    }
    std::cout << std::fixed << std::setprecision(4) << "[measured] " << f << ": duration " << d << " s, peak |wheel speed| " << wmax
              << " rad/s, peak |wheel accel| " << amax << " rad/s^2\n" << std::defaultfloat;
    EXPECT_GT(wmax, 0.1) << f;
    EXPECT_LE(wmax, 0.8) << f;
    EXPECT_LE(amax, 0.2) << f;
  }
}

}  // namespace
}  // namespace skid
