// The recorded VSLAM error series (docs/vslam-error.md): reader, bad input, looped lookup, and
// the plant adding it to its fixes in the true pose's frame.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

#include <unistd.h>

#include "skid/plant.hpp"

namespace skid {
namespace {

const std::string kSource = SKID_SOURCE_DIR;
const std::string kShipped = kSource + "/config/vslam-errors/fr2_desk_orb.csv";

std::string parse_error(const std::string& text) {
  VslamErrorSeries s;
  std::string error;
  if (parse_vslam_error(text, &s, &error)) return "";
  EXPECT_FALSE(error.empty());
  return error.empty() ? "?" : error;
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(VslamError, ParsesCommentsHeaderRows) {
  VslamErrorSeries s;
  std::string error;
  ASSERT_TRUE(parse_vslam_error("# a comment\n\nt, dx, dy, dalpha\n0,0.01,-0.02,0.003\r\n"
                                "0.5,+0.03,0,-1e-3\n1.0,0,0,0\n",
                                &s, &error))
      << error;
  ASSERT_EQ(s.t_s.size(), 3u);
  EXPECT_DOUBLE_EQ(s.dx_m[1], 0.03);
  EXPECT_DOUBLE_EQ(s.dalpha_rad[1], -1e-3);
  EXPECT_DOUBLE_EQ(s.period_s(), 1.5);
}

TEST(VslamError, BadInputNamesTheLine) {
  EXPECT_TRUE(contains(parse_error(""), "no header"));
  EXPECT_TRUE(contains(parse_error("t,x,y\n0,0,0\n"), "line 1: expected the header"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n1,0,0\n"), "line 3: expected 4 columns"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n1,0,0,0,0\n"), "line 3: expected 4 columns"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n1,abc,0,0\n"), "line 3: column 2"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n1,nan,0,0\n"), "column 2"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n1,0,0,inf\n"), "column 4"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n0,0,0,0\n"), "line 3: t must strictly increase"));
  EXPECT_TRUE(contains(parse_error("t,dx,dy,dalpha\n0,0,0,0\n"), "at least 2 rows"));
}

TEST(VslamError, MissingFileNamesThePath) {
  VslamErrorSeries s;
  std::string error;
  EXPECT_FALSE(read_vslam_error_file("/nonexistent/e.csv", &s, &error));
  EXPECT_TRUE(contains(error, "/nonexistent/e.csv")) << error;
  EXPECT_FALSE(read_vslam_error_file("/dev/zero", &s, &error));
  EXPECT_TRUE(contains(error, "not a regular file")) << error;
}

TEST(VslamError, InterpolatesAndLoops) {
  VslamErrorSeries s;
  std::string error;
  // Starts at t = 10 (a series may start anywhere: t = 0 of the run is its first row).
  ASSERT_TRUE(parse_vslam_error("t,dx,dy,dalpha\n10,0,0,0\n11,1,2,0.1\n12,3,0,0.2\n", &s, &error));
  ASSERT_DOUBLE_EQ(s.period_s(), 3.0);
  EXPECT_NEAR(s.at(0.0).x(), 0.0, 1e-12);
  EXPECT_NEAR(s.at(0.5).x(), 0.5, 1e-12);
  EXPECT_NEAR(s.at(0.5).y(), 1.0, 1e-12);
  EXPECT_NEAR(s.at(1.5).x(), 2.0, 1e-12);
  EXPECT_NEAR(s.at(1.5).z(), 0.15, 1e-12);
  // Past the last row it returns to the first over one row spacing, then repeats.
  EXPECT_NEAR(s.at(2.5).x(), 1.5, 1e-12);
  EXPECT_NEAR(s.at(3.0).x(), 0.0, 1e-12);
  EXPECT_NEAR(s.at(4.5).x(), 2.0, 1e-12);
  EXPECT_NEAR(s.at(300.5).y(), 1.0, 1e-9);
}

class TempFile {
 public:
  explicit TempFile(const std::string& text) {
    char name[] = "/tmp/vslam_error_XXXXXX";
    const int fd = mkstemp(name);
    EXPECT_GE(fd, 0);
    path_ = name;
    std::ofstream(path_) << text;
    if (fd >= 0) close(fd);
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The fix is the true pose with the scaled error added in the true pose's frame.
TEST(VslamError, PlantAddsItInThePlatformFrame) {
  TempFile f("t,dx,dy,dalpha\n0,0.1,0.02,0.01\n100,0.1,0.02,0.01\n");
  PlantParams p;
  p.vslam_position_noise_m = 0.0;
  p.vslam_heading_noise_rad = 0.0;
  p.vslam_dropout_probability = 0.0;
  p.vslam_latency_s = 0.0;
  p.vslam_error_file = f.path();
  p.vslam_error_scale = 3.0;
  const Pose start(5.0, -2.0, M_PI / 2);
  Plant plant(p, start);
  VslamFix fix;
  ASSERT_TRUE(plant.poll_vslam(&fix));
  // Heading +y: forward 0.3 m is +y, left 0.06 m is -x.
  EXPECT_NEAR(fix.pose.x(), 5.0 - 0.06, 1e-12);
  EXPECT_NEAR(fix.pose.y(), -2.0 + 0.3, 1e-12);
  EXPECT_NEAR(fix.pose.z(), M_PI / 2 + 0.03, 1e-12);

  p.vslam_error_scale = 0.0;  // scale 0: the fix is the truth
  Plant zero(p, start);
  ASSERT_TRUE(zero.poll_vslam(&fix));
  EXPECT_NEAR((fix.pose - start).norm(), 0.0, 1e-12);
}

TEST(VslamError, PlantRefusesAMissingFileAndANegativeScale) {
  PlantParams p;
  p.vslam_error_file = "/nonexistent/e.csv";
  try {
    Plant plant(p, Pose::Zero());
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "plant.vslam_error_file: /nonexistent/e.csv")) << e.what();
  }
  p.vslam_error_file.clear();
  p.vslam_error_scale = -1.0;
  std::string error;
  EXPECT_FALSE(p.IsValid(&error));
  EXPECT_TRUE(contains(error, "vslam_error_scale")) << error;
}

// The committed series is the one docs/vslam-error.md describes (0.81 cm RMS, 20 Hz, 98.8 s).
TEST(VslamError, ShippedSeriesIsTheDocumentedOne) {
  VslamErrorSeries s;
  std::string error;
  ASSERT_TRUE(read_vslam_error_file(kShipped, &s, &error)) << error;
  ASSERT_EQ(s.t_s.size(), 1977u);
  EXPECT_DOUBLE_EQ(s.t_s.front(), 0.0);
  EXPECT_NEAR(s.t_s.back(), 98.8, 1e-9);
  double sum = 0.0;
  for (size_t i = 0; i < s.t_s.size(); ++i) sum += s.dx_m[i] * s.dx_m[i] + s.dy_m[i] * s.dy_m[i];
  EXPECT_NEAR(std::sqrt(sum / s.t_s.size()), 0.0081, 0.00005);
}

}  // namespace
}  // namespace skid
