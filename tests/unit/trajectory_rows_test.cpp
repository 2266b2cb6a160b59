// make_trajectory_from_rows (skid/trajectory.hpp): rows given as numbers build the same
// trajectory as a file with those rows, and bad rows are refused naming the point.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include "skid/trajectory.hpp"
#include "skid/trajectory_file.hpp"

namespace skid {
namespace {

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path =
      std::string(::testing::TempDir()) + "rows_" + std::to_string(::getpid()) + "_" + name;
  std::ofstream(path) << text;
  return path;
}

void expect_same(const Trajectory& a, const Trajectory& b) {
  ASSERT_NEAR(a.duration_s(), b.duration_s(), 1e-12);
  EXPECT_EQ(a.timed(), b.timed());
  for (double t = 0.0; t <= a.duration_s(); t += 0.37) {
    const ReferenceSample x = a.sample(t), y = b.sample(t);
    EXPECT_NEAR((x.pose - y.pose).norm(), 0.0, 1e-9) << "t " << t;
    EXPECT_NEAR((x.rate - y.rate).norm(), 0.0, 1e-9) << "t " << t;
  }
}

TEST(TrajectoryRows, ATimedTrajectoryIsTheFilesTrajectory) {
  TrajectoryRows rows;
  std::string csv = "t,x,y\n";
  for (int i = 0; i < 8; ++i) {
    rows.t.push_back(2.0 * i);
    rows.x.push_back(0.5 * i);
    rows.y.push_back(0.1 * i * i);
    csv += std::to_string(rows.t.back()) + "," + std::to_string(rows.x.back()) + "," +
           std::to_string(rows.y.back()) + "\n";
  }
  const std::string path = write_file("timed.csv", csv);
  std::string error;
  const auto from_file = load_trajectory_file(path, &error);
  ASSERT_TRUE(from_file) << error;
  // The file's numbers as printed (std::to_string keeps 6 decimals: these are exact).
  const auto from_rows = make_trajectory_from_rows(rows, "rows", &error);
  ASSERT_TRUE(from_rows) << error;
  expect_same(*from_file, *from_rows);
  EXPECT_EQ(from_rows->name(), "rows");
  std::remove(path.c_str());
}

TEST(TrajectoryRows, APathIsTheFilesPath) {
  TrajectoryRows rows;
  std::string csv = "x,y,alpha\n";
  for (int i = 0; i < 10; ++i) {
    rows.x.push_back(1.0 * i);
    rows.y.push_back(i < 5 ? 0.0 : 1.0 * (i - 5));
    rows.alpha.push_back(i < 5 ? 0.0 : 0.5);
    csv += std::to_string(rows.x.back()) + "," + std::to_string(rows.y.back()) + "," +
           std::to_string(rows.alpha.back()) + "\n";
  }
  const std::string path = write_file("path.csv", csv);
  std::string error;
  const auto from_file = load_trajectory_file(path, &error, 0.3);
  ASSERT_TRUE(from_file) << error;
  const auto from_rows = make_trajectory_from_rows(rows, "rows", &error, 0.3);
  ASSERT_TRUE(from_rows) << error;
  EXPECT_FALSE(from_rows->timed());
  expect_same(*from_file, *from_rows);
  std::remove(path.c_str());
}

TEST(TrajectoryRows, BadRowsNameThePoint) {
  std::string error;
  TrajectoryRows rows;
  rows.t = {0, 1, 1, 2, 3};
  rows.x = {0, 1, 2, 3, 4};
  rows.y = {0, 0, 0, 0, 0};
  EXPECT_FALSE(make_trajectory_from_rows(rows, "m", &error));
  EXPECT_NE(error.find("m: point 2: time 1 does not increase"), std::string::npos) << error;
  rows.t = {0, 1, 2, 3, 4};
  rows.y[3] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(make_trajectory_from_rows(rows, "m", &error));
  EXPECT_NE(error.find("point 3: not finite"), std::string::npos) << error;
  rows.y[3] = 0.0;
  rows.alpha = {0, 0};
  EXPECT_FALSE(make_trajectory_from_rows(rows, "m", &error));
  EXPECT_NE(error.find("one value per point"), std::string::npos) << error;
  rows.alpha.clear();
  rows.t = {0, 1, 2};
  rows.x = {0, 1, 2};
  rows.y = {0, 0, 0};
  EXPECT_FALSE(make_trajectory_from_rows(rows, "m", &error));
  EXPECT_NE(error.find("at least 4"), std::string::npos) << error;
  TrajectoryRows turn;  // a path that turns in place
  turn.x = {0, 1, 1, 2, 3};
  turn.y = {0, 0, 0, 0, 0};
  turn.alpha = {0, 0, 1.0, 0, 0};
  EXPECT_FALSE(make_trajectory_from_rows(turn, "m", &error));
  EXPECT_NE(error.find("point 2: a turn in place"), std::string::npos) << error;
}

}  // namespace
}  // namespace skid

namespace skid {
namespace {

// Beyond a platform's map and schedule (docs/references.md, "Limits") a reference is refused with
// the reason, from a file as from rows: the preparation's sampling by arc length would not fit
// in memory (a fuzzer's file with a 1e69 m coordinate: undefined behaviour before).
TEST(TrajectoryRows, ReferencesBeyondTheLimitsAreRefused) {
  std::string err;
  TrajectoryRows far;
  for (int i = 0; i < 5; ++i) {
    far.t.push_back(i);
    far.x.push_back(i);
    far.y.push_back(i == 3 ? 7.8e69 : 0.0);
  }
  EXPECT_EQ(make_trajectory_from_rows(far, "far", &err), nullptr);
  EXPECT_NE(err.find("row 4"), std::string::npos) << err;
  EXPECT_NE(err.find("coordinate beyond"), std::string::npos) << err;
  TrajectoryRows zigzag;  // every point near the origin, 2e5 m of path
  for (int i = 0; i < 20; ++i) {
    zigzag.x.push_back(i % 2 ? 1e4 : 0.0);
    zigzag.y.push_back(0.1 * i);
  }
  err.clear();
  EXPECT_EQ(make_trajectory_from_rows(zigzag, "zigzag", &err, 0.25), nullptr);
  EXPECT_NE(err.find("long: at most"), std::string::npos) << err;
  TrajectoryRows slow;
  for (int i = 0; i < 5; ++i) {
    slow.t.push_back(1e5 * i);
    slow.x.push_back(i);
    slow.y.push_back(0.0);
  }
  err.clear();
  EXPECT_EQ(make_trajectory_from_rows(slow, "slow", &err), nullptr);
  EXPECT_NE(err.find("lasts"), std::string::npos) << err;
  const std::string path = write_file("far.txt", "100 0 0 0 0 0 0 1\n101 1 0 0 0 0 0 1\n"
                                                 "102 2 0 0 0 0 0 1\n103 3 7.8e69 0 0 0 0 1\n"
                                                 "104 4 0 0 0 0 0 1\n");
  err.clear();
  EXPECT_EQ(load_trajectory_file(path, &err), nullptr);
  std::remove(path.c_str());
  EXPECT_NE(err.find("coordinate beyond"), std::string::npos) << err;
}

// Rows inside the limits whose times are uneven (a microsecond beside three hours): the natural
// spline through them swings past the map, and the heading's table by arc length would take
// minutes and gigabytes (a fuzzer's timeout). The spline's own extent is refused, with a hint.
TEST(TrajectoryRows, ASplineSwingingBeyondTheLimitsIsRefused) {
  TrajectoryRows uneven;
  uneven.t = {0.0, 1e-6, 1e4, 1e4 + 1e-6, 2e4};
  uneven.x = {0.0, 0.0, 0.0, 1.0, 0.0};
  uneven.y = {0.0, 1.0, 0.0, 0.0, 0.0};
  std::string err;
  EXPECT_EQ(make_trajectory_from_rows(uneven, "uneven", &err), nullptr);
  EXPECT_NE(err.find("the spline through the rows"), std::string::npos) << err;
  EXPECT_NE(err.find("are the times uneven?"), std::string::npos) << err;
  uneven.alpha = {0.0, 0.0, 0.0, 0.0, 0.0};  // a heading given: the positions still swing
  err.clear();
  EXPECT_EQ(make_trajectory_from_rows(uneven, "uneven", &err), nullptr);
  EXPECT_NE(err.find("the spline through the rows"), std::string::npos) << err;
  uneven.t = {0.0, 1.0, 2.0, 3.0, 4.0};  // the same points, evenly timed: a trajectory
  err.clear();
  EXPECT_NE(make_trajectory_from_rows(uneven, "even", &err), nullptr) << err;
}

}  // namespace
}  // namespace skid
