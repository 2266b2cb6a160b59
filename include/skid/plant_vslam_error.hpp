// A recorded VSLAM error that the simulated platform adds to its fixes (plant.vslam_error_file;
// docs/plants.md): parsed from CSV, looped over a run.
#pragma once
#include <string>
#include <vector>

#include "skid/types.hpp"

namespace skid {

// A recorded VSLAM error: rows of time and the error (estimate minus truth) in the true pose's
// frame, x forward, y left [s, m, m, rad]. Times start anywhere, strictly increase, >= 2 rows.
struct VslamErrorSeries {
  std::vector<double> t_s, dx_m, dy_m, dalpha_rad;
  bool empty() const { return t_s.empty(); }
  // The loop's period: the span plus one mean row spacing (the last row joins the first).
  double period_s() const;
  // The error at time t_s from the series' start, looped: after the last row it returns to the
  // first over one mean row spacing and starts again; linear between rows. No allocation.
  Vec3 at(double t_s) const;
};

// CSV text: '#' comment lines, one header `t,dx,dy,dalpha`, then rows of 4 finite numbers.
// False and *error "line N: ..." on anything else (too few rows, times not increasing).
bool parse_vslam_error(const std::string& text, VslamErrorSeries* series, std::string* error);
// The same for a file (a regular file of at most kMaxTrajectoryFileBytes); errors start with the
// path.
bool read_vslam_error_file(const std::string& path, VslamErrorSeries* series, std::string* error);

}  // namespace skid
