// Reference trajectories from files (CSV `t,x,y[,alpha]` or TUM), interpolated by natural cubic
// splines (C2) with analytic rates.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "skid/trajectory_file.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace {

// A platform's map and schedule (docs/references.md, "Limits"): the preparation samples a
// reference by arc length and by time, so a reference beyond these would not fit in memory or
// in time; a coordinate beyond kMaxCoordinate_m keeps less than a millimetre of precision.
constexpr double kMaxCoordinate_m = 1e7;
constexpr double kMaxPathLength_m = 1e5;
constexpr double kMaxDuration_s = 1e5;

// Natural cubic spline through (t_i, y_i): zero second derivative at both ends.
class NaturalSpline {
 public:
  NaturalSpline() = default;
  NaturalSpline(const std::vector<double>& t, const std::vector<double>& y) : y_(y) {
    const size_t n = t.size();
    m_.assign(n, 0.0);
    if (n < 3) return;
    // Tridiagonal system for the interior second derivatives (Thomas algorithm).
    std::vector<double> diag(n, 0.0), rhs(n, 0.0), upper(n, 0.0);
    for (size_t i = 1; i + 1 < n; ++i) {
      const double h0 = t[i] - t[i - 1], h1 = t[i + 1] - t[i];
      diag[i] = 2.0 * (h0 + h1);
      upper[i] = h1;
      rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
      if (i > 1) {  // eliminate the sub-diagonal entry h0
        const double f = h0 / diag[i - 1];
        diag[i] -= f * upper[i - 1];
        rhs[i] -= f * rhs[i - 1];
      }
    }
    for (size_t i = n - 2; i >= 1; --i) {
      m_[i] = (rhs[i] - upper[i] * m_[i + 1]) / diag[i];
      if (i == 1) break;
    }
  }

  // Value, first and second derivative on interval i = [t_i, t_{i+1}] at local coordinate b.
  void eval(size_t i, double h, double b, double* v, double* d, double* dd) const {
    const double a = 1.0 - b;
    const double y0 = y_[i], y1 = y_[i + 1], m0 = m_[i], m1 = m_[i + 1];
    *v = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
    *d = (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
    *dd = a * m0 + b * m1;
  }

 private:
  std::vector<double> y_;
  std::vector<double> m_;
};

// The representative of `a` (mod pi) closest to `near`.
double near_mod_pi(double a, double near) {
  const double d = a - near;
  return near + (d - M_PI * std::round(d / M_PI));
}

// A path sampled every step_m of arc length, from a polyline given as arc length and positions
// (arc non-decreasing): its tangent at arc length s from a least-squares cubic over a window of
// arc length, in the manner of a Savitzky-Golay derivative (a circle's tangent exactly, a
// changing curvature to fourth order).
class PathByArc {
 public:
  PathByArc(const std::vector<double>& arc, const std::vector<double>& x,
            const std::vector<double>& y, double step_m)
      : step_m_(step_m) {
    const double length_m = arc.back();
    const size_t n = static_cast<size_t>(std::floor(length_m / step_m_)) + 1;
    size_t j = 0;
    for (size_t k = 0; k < n; ++k) {
      const double s = static_cast<double>(k) * step_m_;
      while (j + 1 < arc.size() && arc[j + 1] < s) ++j;
      const size_t j1 = std::min(j + 1, arc.size() - 1);
      const double d = arc[j1] - arc[j], f = d > 0.0 ? std::clamp((s - arc[j]) / d, 0.0, 1.0) : 0.0;
      s_.push_back(s);
      x_.push_back(x[j] + f * (x[j1] - x[j]));
      y_.push_back(y[j] + f * (y[j1] - y[j]));
    }
    if (length_m > s_.back()) {  // the end itself
      s_.push_back(length_m);
      x_.push_back(x.back());
      y_.push_back(y.back());
    }
  }

  // Direction of increasing arc length at s, fitted over [lo, hi]; NaN when the window holds
  // too little path to say (fewer than two samples apart).
  double tangent(double s, double lo, double hi) const {
    Eigen::Vector2d p, d;
    if (!fit(s, lo, hi, &p, &d) || (d(0) == 0.0 && d(1) == 0.0))
      return std::numeric_limits<double>::quiet_NaN();
    return std::atan2(d(1), d(0));
  }

  // The position at s of a weighted straight line over [lo, hi] (a local linear fit: it rounds a
  // corner over the window, where the cubic of the heading would follow it); false (and *p
  // unchanged) when the window cannot say.
  bool position(double s, double lo, double hi, Eigen::Vector2d* p) const {
    Eigen::Vector2d q, d;
    if (!fit(s, lo, hi, &q, &d, /*max_degree=*/1)) return false;
    *p = q;
    return true;
  }

 private:
  // The weighted polynomial (cubic unless max_degree says less) at s: its value *p and its
  // slope *d (per window length).
  bool fit(double s, double lo, double hi, Eigen::Vector2d* p, Eigen::Vector2d* d,
           int max_degree = 3) const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
    Eigen::Vector4d rx = Eigen::Vector4d::Zero(), ry = Eigen::Vector4d::Zero();
    const double scale = std::max(hi - lo, 1e-9);  // conditioning: sigma in window units
    size_t k = static_cast<size_t>(std::max(0.0, std::floor(lo / step_m_)));
    long used = 0;
    for (; k < s_.size() && s_[k] <= hi + 1e-12; ++k) {
      if (s_[k] < lo - 1e-12) continue;
      const double q = (s_[k] - s) / scale;
      // Weights falling smoothly to 0 at the window's edges: as the window slides, samples enter
      // and leave without a step in the fit, so the heading's slope (the yaw rate) is smooth.
      const double r = (s_[k] - 0.5 * (lo + hi)) / (0.5 * scale);
      const double w = (1.0 - r * r) * (1.0 - r * r);
      if (!(w > 0.0)) continue;
      const Eigen::Vector4d e(1.0, q, q * q, q * q * q);
      m += w * e * e.transpose();
      rx += w * e * x_[k];
      ry += w * e * y_[k];
      ++used;
    }
    if (used < 2) return false;
    // Fewer samples than coefficients: the fit's degree drops to what they determine.
    const int degree = static_cast<int>(std::min<long>(max_degree, used - 1));
    const auto mm = m.topLeftCorner(degree + 1, degree + 1);
    const Eigen::VectorXd bx = mm.ldlt().solve(rx.head(degree + 1));
    const Eigen::VectorXd by = mm.ldlt().solve(ry.head(degree + 1));
    if (!(bx.allFinite() && by.allFinite())) return false;
    *p = Eigen::Vector2d(bx(0), by(0));
    *d = Eigen::Vector2d(bx(1), by(1));
    return true;
  }

  double step_m_;
  std::vector<double> s_, x_, y_;
};

struct Rows {
  std::vector<double> t, x, y, alpha;  // alpha empty when the file has none
  bool oriented = false;  // TUM: some quaternion is not the identity
  bool timed = true;      // false: a geometric path, t from the arc length at the cruise speed
};

class SplineTrajectory final : public Trajectory {
 public:
  SplineTrajectory(const Rows& rows, std::string name)
      : name_(std::move(name)), timed_(rows.timed) {
    const double t0 = rows.t.front();
    for (double t : rows.t) t_.push_back(t - t0);  // the file starts at t = 0
    px_ = rows.x;
    py_ = rows.y;
    x_ = NaturalSpline(t_, rows.x);
    y_ = NaturalSpline(t_, rows.y);
    sample_grid();
    beyond_limits_ = spline_beyond_limits();
    if (!beyond_limits_.empty()) return;  // refused: no heading table for a path this long
    has_alpha_ = !rows.alpha.empty();
    if (has_alpha_) {
      // Unwrap row by row so the spline never sees a 2 pi jump.
      std::vector<double> a(rows.alpha.size());
      a[0] = rows.alpha[0];
      for (size_t i = 1; i < a.size(); ++i) a[i] = unwrap_near(rows.alpha[i], a[i - 1]);
      alpha_ = NaturalSpline(t_, a);
    } else {
      build_heading_table();
    }
  }

  ReferenceSample sample(double t_s) const override {
    const double duration = t_.back();
    const bool at_rest = !(t_s > 0.0) || t_s >= duration;  // NaN holds the start
    const double t = !(t_s > 0.0) ? 0.0 : std::min(t_s, duration);
    size_t i;
    double h, b;
    locate(t, &i, &h, &b);
    double px, xd, xdd, py, yd, ydd;
    x_.eval(i, h, b, &px, &xd, &xdd);
    y_.eval(i, h, b, &py, &yd, &ydd);
    double alpha, alphad;
    if (has_alpha_) {
      double add;
      alpha_.eval(i, h, b, &alpha, &alphad, &add);
    } else {
      heading_from_motion(i, b, &alpha, &alphad);
    }
    ReferenceSample r;
    r.pose = Pose(px, py, alpha);
    if (!at_rest) {
      r.rate = Vec3(xd, yd, alphad);
      r.speed_mps = xd * std::cos(alpha) + yd * std::sin(alpha);
      r.yaw_rate_radps = alphad;
    }
    return r;
  }
  double duration_s() const override { return t_.back(); }
  // "" when the spline through the rows stays within the limits, else why not: rows within
  // them still give a spline beyond when their times are uneven (a natural spline through a
  // microsecond's interval beside an hour's swings kilometres in the hour).
  const std::string& beyond_limits() const { return beyond_limits_; }
  const std::string& name() const override { return name_; }
  bool timed() const override { return timed_; }

 private:
  static constexpr int kSub = 8;  // heading reference points per knot interval
  // The geometry's length scale: about half the platform's length (3.7 m), so noise of a
  // centimetre in the logged positions tilts the fitted tangent by well under 0.01 rad.
  static constexpr double kHeadingFit_m = 2.0;
  static constexpr double kMinMotion_m = 1e-3;  // shorter motions are not motions of their own

  void locate(double t, size_t* i, double* h, double* b) const {
    const auto it = std::upper_bound(t_.begin(), t_.end(), t);
    size_t k = static_cast<size_t>(it - t_.begin());
    k = std::min(std::max<size_t>(k, 1), t_.size() - 1);
    *i = k - 1;
    *h = t_[k] - t_[k - 1];
    *b = (t - t_[k - 1]) / *h;
  }

  // Heading = direction of motion along the path's geometry, taken modulo pi: where the motion
  // reverses (a file that backs up) the heading stays continuous and the signed speed goes
  // negative instead of the heading flipping by pi. The derivative of the spline is not used:
  // where the path is slow a logged position's last digit, or a natural spline ringing around
  // repeated rows, points it anywhere. The heading is the tangent of a cubic fitted over
  // kHeadingFit_m of arc length (docs/references.md, "Heading"), the window centred where it
  // can be, and never across a rest or a reversal: the path splits into motions there, and a
  // window near a motion's end shifts inside it. So a start heads the coming metres, a pause the
  // next motion, the end the last one, and the start fixes which way is forward.
  // The heading lives on a grid of kSub points per knot interval, a natural spline through them
  // (the yaw rate is its derivative).
  // The position spline on the grid (kSub points per knot interval): where it is, how fast and
  // its arc length there.
  void sample_grid() {
    const size_t n_int = t_.size() - 1, n_grid = n_int * kSub + 1;
    gx_.assign(n_grid, 0.0);
    gy_.assign(n_grid, 0.0);
    vx_.assign(n_grid, 0.0);
    vy_.assign(n_grid, 0.0);
    arc_.assign(n_grid, 0.0);
    grid_t_.assign(n_grid, 0.0);
    for (size_t g = 0; g < n_grid; ++g) {
      const size_t i = std::min(g / kSub, n_int - 1);
      const double h = t_[i + 1] - t_[i], b = static_cast<double>(g - i * kSub) / kSub;
      double dd;
      x_.eval(i, h, b, &gx_[g], &vx_[g], &dd);
      y_.eval(i, h, b, &gy_[g], &vy_[g], &dd);
      grid_t_[g] = t_[i] + b * h;
      arc_[g] = g == 0 ? 0.0 : arc_[g - 1] + std::hypot(gx_[g] - gx_[g - 1], gy_[g] - gy_[g - 1]);
    }
  }

  std::string spline_beyond_limits() const {
    char line[200];
    for (size_t g = 0; g < gx_.size(); ++g) {
      if (!(std::abs(gx_[g]) <= kMaxCoordinate_m && std::abs(gy_[g]) <= kMaxCoordinate_m)) {
        std::snprintf(line, sizeof line,
                      "the spline through the rows reaches x %.6g m, y %.6g m at t = %.6g s: a "
                      "coordinate beyond %.0e m (are the times uneven?)",
                      gx_[g], gy_[g], grid_t_[g], kMaxCoordinate_m);
        return line;
      }
    }
    if (!(arc_.back() <= kMaxPathLength_m)) {
      std::snprintf(line, sizeof line,
                    "the spline through the rows is %.6g m long: at most %.0e m (are the times "
                    "uneven?)",
                    arc_.back(), kMaxPathLength_m);
      return line;
    }
    return "";
  }

  void build_heading_table() {
    const size_t n_int = t_.size() - 1, n_grid = n_int * kSub + 1;
    const std::vector<double>&gx = gx_, &gy = gy_, &vx = vx_, &vy = vy_, &arc = arc_;
    std::vector<double> speed(n_grid);
    for (size_t g = 0; g < n_grid; ++g) speed[g] = std::hypot(vx[g], vy[g]);
    // At rest: the rows do not move (repeated rows, whatever the spline rings in between), or
    // the spline nearly stands still.
    double extent = 0.0;
    for (size_t k = 1; k < t_.size(); ++k)
      extent = std::max(extent, std::hypot(px_[k] - px_[0], py_[k] - py_[0]));
    const double vmax = *std::max_element(speed.begin(), speed.end());
    std::vector<bool> rest(n_grid);
    for (size_t g = 0; g < n_grid; ++g) {
      const size_t i = std::min(g / kSub, n_int - 1);
      rest[g] = speed[g] <= 1e-3 * vmax ||
                std::hypot(px_[i + 1] - px_[i], py_[i + 1] - py_[i]) <= 1e-6 * extent;
    }
    // Motions: a new one begins where the path comes to rest (the rest belongs to the motion
    // that leaves it) or reverses without resting; one shorter than kMinMotion_m (the spline
    // ringing around a stop) joins the next, or the last one before it at the end.
    std::vector<size_t> first{0};
    for (size_t g = 1; g < n_grid; ++g) {
      const bool enters_rest = rest[g] && !rest[g - 1];
      const bool reverses = !rest[g] && !rest[g - 1] && vx[g] * vx[g - 1] + vy[g] * vy[g - 1] < 0.0;
      if (enters_rest || reverses) first.push_back(g);
    }
    first.push_back(n_grid);
    for (size_t m = 0; m + 2 < first.size();) {  // [first[m], first[m + 1]) and a next one
      if (arc[first[m + 1] - 1] - arc[first[m]] < kMinMotion_m) first.erase(first.begin() + m + 1);
      else ++m;
    }
    if (first.size() > 2 && arc[n_grid - 1] - arc[first[first.size() - 2]] < kMinMotion_m)
      first.erase(first.end() - 2);
    const PathByArc path(arc, gx, gy, kHeadingFit_m / 32.0);
    table_.assign(n_grid, std::numeric_limits<double>::quiet_NaN());
    for (size_t m = 0; m + 1 < first.size(); ++m) {
      const double a = arc[first[m]], b = arc[first[m + 1] - 1];
      for (size_t g = first[m]; g < first[m + 1]; ++g) {
        double lo = std::clamp(arc[g] - 0.5 * kHeadingFit_m, a, std::max(a, b - kHeadingFit_m));
        table_[g] = path.tangent(arc[g], lo, std::min(b, lo + kHeadingFit_m));
      }
    }
    // A motion too short to say (the final rest) keeps the heading before it; the start, if the
    // first motion is, the first one known after it; a path that never moves heads 0.
    double known = 0.0;
    for (size_t g = 0; g < n_grid; ++g)
      if (std::isfinite(table_[g])) { known = table_[g]; break; }
    table_[0] = std::isfinite(table_[0]) ? table_[0] : known;
    for (size_t g = 1; g < n_grid; ++g)
      table_[g] = std::isfinite(table_[g]) ? near_mod_pi(table_[g], table_[g - 1]) : table_[g - 1];
    heading_ = NaturalSpline(grid_t_, table_);  // C2 between the grid points, as the positions
  }

  void heading_from_motion(size_t i, double b, double* alpha, double* alphad) const {
    const double fg = (static_cast<double>(i) + b) * kSub;
    const size_t g = std::min(static_cast<size_t>(fg), table_.size() - 2);
    const double h = grid_t_[g + 1] - grid_t_[g];
    const double f = std::clamp(fg - static_cast<double>(g), 0.0, 1.0);
    double add;
    heading_.eval(g, h, f, alpha, alphad, &add);
  }

  std::string name_;
  bool timed_ = true;
  std::vector<double> t_;
  NaturalSpline x_, y_, alpha_, heading_;
  bool has_alpha_ = false;
  std::vector<double> px_, py_;  // the rows' positions
  std::vector<double> table_;   // heading on the grid (kSub points per knot interval)
  std::vector<double> gx_, gy_, vx_, vy_, arc_;  // the position spline on that grid
  std::string beyond_limits_;
  std::vector<double> grid_t_;  // the grid's times
};

// ---- parsing ------------------------------------------------------------------------------

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::vector<std::string> split_csv(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, ',')) out.push_back(trim(cur));
  if (!s.empty() && s.back() == ',') out.push_back("");
  return out;
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool parse_number(const std::string& tok, double* v) {
  const char* b = tok.data();
  const char* e = b + tok.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return false;
  const auto res = std::from_chars(b, e, *v);
  return res.ec == std::errc() && res.ptr == e;
}

class Parser {
 public:
  static constexpr double kRepeatM = 1e-6;  // a path's point this close to the last is a repeat

  explicit Parser(const std::string& path) : path_(path) {}

  bool fail(int line, const std::string& msg, std::string* error) const {
    if (error) *error = path_ + ":" + std::to_string(line) + ": " + msg;
    return false;
  }

  bool fail_text(const std::string& msg, std::string* error) const {
    if (error) *error = path_ + ": " + msg;
    return false;
  }

  // Parses one data row of `ncols` numbers; true on success.
  bool row(const std::vector<std::string>& toks, size_t ncols, int line, std::vector<double>* vals,
           std::string* error) const {
    if (toks.size() != ncols)
      return fail(line,
                  "expected " + std::to_string(ncols) + " columns, got " +
                      std::to_string(toks.size()),
                  error);
    vals->resize(ncols);
    for (size_t c = 0; c < ncols; ++c) {
      if (!parse_number(toks[c], &(*vals)[c]))
        return fail(line, "column " + std::to_string(c + 1) + " ('" + toks[c] + "') is not a number",
                    error);
      if (!std::isfinite((*vals)[c]))
        return fail(line, "column " + std::to_string(c + 1) + " ('" + toks[c] + "') is not finite",
                    error);
    }
    return true;
  }

  bool parse(std::istream& in, Rows* rows, std::string* error) const {
    enum class Format { kUnknown, kCsv, kCsvAlpha, kPath, kPathAlpha, kTum } fmt = Format::kUnknown;
    std::string raw;
    int line = 0;
    std::vector<double> v;
    while (std::getline(in, raw)) {
      ++line;
      if (line == 1 && raw.compare(0, 3, "\xEF\xBB\xBF") == 0) raw.erase(0, 3);  // UTF-8 BOM
      const std::string s = trim(raw);
      if (s.empty() || s[0] == '#') continue;
      std::vector<std::string> toks;
      if (fmt == Format::kUnknown) {
        if (s.find(',') != std::string::npos) {
          toks = split_csv(s);
          for (auto& tk : toks) tk = lower(tk);
          if (toks == std::vector<std::string>{"t", "x", "y"}) {
            fmt = Format::kCsv;
          } else if (toks == std::vector<std::string>{"t", "x", "y", "alpha"}) {
            fmt = Format::kCsvAlpha;
          } else if (toks == std::vector<std::string>{"x", "y"}) {
            fmt = Format::kPath;
          } else if (toks == std::vector<std::string>{"x", "y", "alpha"}) {
            fmt = Format::kPathAlpha;
          } else {
            return fail(line,
                        "expected the CSV header 't,x,y', 't,x,y,alpha' (a trajectory) or 'x,y', "
                        "'x,y,alpha' (a path), got '" + s + "'",
                        error);
          }
          continue;
        }
        toks = split_ws(s);
        double dummy;
        if (!parse_number(toks[0], &dummy))
          return fail(line,
                      "unrecognised format: expected a CSV header 't,x,y' or 't,x,y,alpha', or "
                      "TUM rows 't tx ty tz qx qy qz qw'",
                      error);
        fmt = Format::kTum;
      }
      double t, x, y, a = 0.0;
      if (fmt == Format::kTum) {
        if (!row(split_ws(s), 8, line, &v, error)) return false;
        t = v[0], x = v[1], y = v[2];
        const double qx = v[4], qy = v[5], qz = v[6], qw = v[7];
        const double n2 = qx * qx + qy * qy + qz * qz + qw * qw;
        if (!(n2 > 1e-12)) return fail(line, "quaternion has zero norm", error);
        rows->oriented = rows->oriented || qx != 0.0 || qy != 0.0 || qz != 0.0;
        // Yaw about world z; this form does not need a unit quaternion.
        a = std::atan2(2.0 * (qw * qz + qx * qy), qw * qw + qx * qx - qy * qy - qz * qz);
      } else if (fmt == Format::kPath || fmt == Format::kPathAlpha) {
        const size_t n = fmt == Format::kPathAlpha ? 3 : 2;
        if (!row(split_csv(s), n, line, &v, error)) return false;
        x = v[0], y = v[1];
        if (n == 3) a = v[2];
        // Time along the path; the cruise speed scales it after parsing. A repeated point (a
        // planner's path often has them) adds nothing and is dropped; repeated with another
        // heading it is a turn in place, which a path's schedule does not time.
        const double step_m =
            rows->t.empty() ? 1.0 : std::hypot(x - rows->x.back(), y - rows->y.back());
        if (step_m <= kRepeatM) {
          if (n == 3 && std::abs(wrap_angle(a - rows->alpha.back())) > 1e-6)
            return fail(line,
                        "a turn in place (the point repeats the previous one with another "
                        "heading) cannot be timed in a path; give a timed trajectory",
                        error);
          continue;
        }
        t = rows->t.empty() ? 0.0 : rows->t.back() + step_m;
      } else {
        const size_t n = fmt == Format::kCsvAlpha ? 4 : 3;
        if (!row(split_csv(s), n, line, &v, error)) return false;
        t = v[0], x = v[1], y = v[2];
        if (n == 4) a = v[3];
      }
      // TUM rows whose time stamps are all equal carry no timing: a path (checked at the end).
      const bool tum_untimed_so_far = fmt == Format::kTum && !rows->t.empty() &&
                                      t == rows->t.front() && rows->t.back() == rows->t.front();
      if (!rows->t.empty() && !(t > rows->t.back()) && !tum_untimed_so_far) {
        std::ostringstream m;
        m.precision(17);
        m << "time " << t << " does not increase (previous row: " << rows->t.back()
          << "); times must strictly increase";
        return fail(line, m.str(), error);
      }
      rows->t.push_back(t);
      rows->x.push_back(x);
      rows->y.push_back(y);
      if (fmt != Format::kCsv && fmt != Format::kPath) rows->alpha.push_back(a);
    }
    rows->timed = fmt != Format::kPath && fmt != Format::kPathAlpha;
    if (fmt == Format::kTum && rows->t.size() > 1 && rows->t.back() != rows->t.front()) {
      // Equal leading time stamps were let through in case every stamp is equal; they are not.
      for (size_t i = 1; i < rows->t.size(); ++i)
        if (!(rows->t[i] > rows->t[i - 1]))
          return fail_text("row " + std::to_string(i + 1) + ": time " + std::to_string(rows->t[i]) +
                               " does not increase (previous row: " + std::to_string(rows->t[i - 1]) +
                               "); times must strictly increase",
                           error);
    }
    if (fmt == Format::kTum && rows->t.size() > 1 && rows->t.back() == rows->t.front()) {
      // Arc length as the path's time, as for CSV `x,y`.
      rows->timed = false;
      rows->t[0] = 0.0;
      for (size_t i = 1; i < rows->t.size(); ++i) {
        rows->t[i] = rows->t[i - 1] + std::hypot(rows->x[i] - rows->x[i - 1], rows->y[i] - rows->y[i - 1]);
        if (!(rows->t[i] > rows->t[i - 1]))
          return fail_text("row " + std::to_string(i + 1) +
                               " repeats the previous position; a path's points must be distinct "
                               "(the time stamps are all equal, so the file is read as a path)",
                           error);
      }
    }
    if (in.bad()) {  // e.g. a directory
      if (error) *error = "cannot read trajectory file '" + path_ + "': " + std::strerror(errno);
      return false;
    }
    if (fmt == Format::kUnknown) {
      if (error) *error = path_ + ": no header and no data (empty trajectory file)";
      return false;
    }
    // A TUM file whose every quaternion is the identity is a position-only log (no orientation
    // was measured): its heading comes from the motion, as for CSV `t,x,y`.
    if (fmt == Format::kTum && !rows->oriented) rows->alpha.clear();
    if (rows->t.size() < 4) {
      if (error)
        *error = path_ + ": need at least 4 data rows, got " + std::to_string(rows->t.size());
      return false;
    }
    return true;
  }

 private:
  std::string path_;
};

// A geometric path's points (planner output: a polyline with corners) smoothed so that the
// positions and the heading describe one curve (docs/references.md, "Geometric paths"): each
// point moves to a weighted straight line fitted over kPathSmoothM of path around it, twice the
// heading's fit, so that the heading's cubic follows the smoothed curve's turns; never across a
// reversal (a cusp: consecutive steps more than 90 degrees apart), whose points and the path's
// ends stay where they are, the window narrowing towards them. rows->t is arc length on entry
// and on return.
constexpr double kPathSmoothM = 4.0;
void smooth_path(Rows* rows) {
  const size_t n = rows->t.size();
  if (n < 4) return;
  std::vector<size_t> pinned{0};
  for (size_t i = 1; i + 1 < n; ++i) {
    const double ax = rows->x[i] - rows->x[i - 1], ay = rows->y[i] - rows->y[i - 1];
    const double bx = rows->x[i + 1] - rows->x[i], by = rows->y[i + 1] - rows->y[i];
    if (ax * bx + ay * by < 0.0) pinned.push_back(i);
  }
  pinned.push_back(n - 1);
  const PathByArc path(rows->t, rows->x, rows->y, kPathSmoothM / 32.0);
  std::vector<double> x = rows->x, y = rows->y;
  for (size_t m = 0; m + 1 < pinned.size(); ++m) {
    const double a = rows->t[pinned[m]], b = rows->t[pinned[m + 1]];
    for (size_t i = pinned[m] + 1; i < pinned[m + 1]; ++i) {
      // Centred, and narrowing towards a pinned point, which the curve then reaches smoothly.
      const double si = rows->t[i], half = std::min({0.5 * kPathSmoothM, si - a, b - si});
      Eigen::Vector2d p(rows->x[i], rows->y[i]);
      if (half > 0.0 && path.position(si, si - half, si + half, &p)) {
        x[i] = p(0);
        y[i] = p(1);
      }
    }
  }
  // The smoothed points, a repeat (a corner drawn in) dropped, timed by their own arc length.
  Rows out;
  out.alpha.clear();
  for (size_t i = 0; i < n; ++i) {
    const double step = i == 0 ? 1.0 : std::hypot(x[i] - out.x.back(), y[i] - out.y.back());
    if (i > 0 && step <= Parser::kRepeatM) continue;
    out.t.push_back(i == 0 ? 0.0 : out.t.back() + step);
    out.x.push_back(x[i]);
    out.y.push_back(y[i]);
    if (!rows->alpha.empty()) out.alpha.push_back(rows->alpha[i]);
  }
  out.oriented = rows->oriented;
  out.timed = rows->timed;
  if (out.t.size() >= 4) *rows = out;
}

}  // namespace

namespace {

// "" when the rows are within the limits, else why not.
std::string beyond_limits(const Rows& rows) {
  char line[160];
  double arc_m = 0.0;
  for (size_t i = 0; i < rows.x.size(); ++i) {
    if (!(std::abs(rows.x[i]) <= kMaxCoordinate_m && std::abs(rows.y[i]) <= kMaxCoordinate_m)) {
      std::snprintf(line, sizeof line, "row %zu: x %.6g m, y %.6g m: a coordinate beyond %.0e m",
                    i + 1, rows.x[i], rows.y[i], kMaxCoordinate_m);
      return line;
    }
    if (i > 0) arc_m += std::hypot(rows.x[i] - rows.x[i - 1], rows.y[i] - rows.y[i - 1]);
  }
  if (!(arc_m <= kMaxPathLength_m)) {
    std::snprintf(line, sizeof line, "the path is %.6g m long: at most %.0e m", arc_m,
                  kMaxPathLength_m);
    return line;
  }
  if (rows.timed && !rows.t.empty() && !(rows.t.back() - rows.t.front() <= kMaxDuration_s)) {
    std::snprintf(line, sizeof line, "it lasts %.6g s: at most %.0e s",
                  rows.t.back() - rows.t.front(), kMaxDuration_s);
    return line;
  }
  return "";
}

// The parsed rows to a trajectory: a path smoothed and timed at the cruise speed.
std::unique_ptr<Trajectory> build_from_rows(Rows rows, const std::string& path, std::string* error,
                                            double cruise_speed_mps) {
  if (const std::string why = beyond_limits(rows); !why.empty()) {
    if (error) *error = path + ": " + why;
    return nullptr;
  }
  if (!rows.timed) {
    smooth_path(&rows);
    if (!(cruise_speed_mps > 0.0) || !std::isfinite(cruise_speed_mps)) {
      if (error) *error = path + ": a path needs trajectory.cruise_speed_mps > 0";
      return nullptr;
    }
    for (double& t : rows.t) t /= cruise_speed_mps;  // arc length -> time at the cruise speed
  }
  auto trajectory = std::make_unique<SplineTrajectory>(rows, path);
  if (const std::string& why = trajectory->beyond_limits(); !why.empty()) {
    if (error) *error = path + ": " + why;
    return nullptr;
  }
  return trajectory;
}
}  // namespace

std::unique_ptr<Trajectory> load_trajectory_file(const std::string& path, std::string* error,
                                                 double cruise_speed_mps) {
  // Only a regular file of bounded size: a FIFO or /dev/zero is refused unread.
  std::string text, e;
  if (read_text_file(path, kMaxTrajectoryFileBytes, &text, &e) != TextFileError::kNone) {
    if (error) *error = "trajectory file " + e;
    return nullptr;
  }
  std::istringstream in(text);
  Rows rows;
  if (!Parser(path).parse(in, &rows, error)) return nullptr;
  return build_from_rows(std::move(rows), path, error, cruise_speed_mps);
}

std::unique_ptr<Trajectory> make_trajectory_from_rows(const TrajectoryRows& given,
                                                      const std::string& name, std::string* error,
                                                      double cruise_speed_mps) {
  // The parser's rules, applied to rows that came as numbers: finite, times increasing, a
  // path's repeated point dropped (a turn in place refused), at least 4 rows.
  const size_t n = given.x.size();
  auto fail = [&](const std::string& msg) {
    if (error) *error = name + ": " + msg;
    return nullptr;
  };
  const bool timed = !given.t.empty();
  if (given.y.size() != n || (timed && given.t.size() != n) ||
      (!given.alpha.empty() && given.alpha.size() != n))
    return fail("t, x, y and alpha must have one value per point");
  Rows rows;
  rows.timed = timed;
  rows.oriented = !given.alpha.empty();
  for (size_t i = 0; i < n; ++i) {
    const std::string at = "point " + std::to_string(i) + ": ";
    const double x = given.x[i], y = given.y[i];
    const double a = given.alpha.empty() ? 0.0 : given.alpha[i];
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(a) ||
        (timed && !std::isfinite(given.t[i])))
      return fail(at + "not finite");
    double t;
    if (timed) {
      t = given.t[i];
      if (!rows.t.empty() && !(t > rows.t.back())) {
        std::ostringstream m;
        m.precision(17);
        m << at << "time " << t << " does not increase (previous point: " << rows.t.back()
          << "); times must strictly increase";
        return fail(m.str());
      }
    } else {
      const double step_m =
          rows.t.empty() ? 1.0 : std::hypot(x - rows.x.back(), y - rows.y.back());
      if (step_m <= Parser::kRepeatM) {
        if (!given.alpha.empty() && std::abs(wrap_angle(a - rows.alpha.back())) > 1e-6)
          return fail(at + "a turn in place (the point repeats the previous one with another "
                           "heading) cannot be timed in a path; give a timed trajectory");
        continue;
      }
      t = rows.t.empty() ? 0.0 : rows.t.back() + step_m;
    }
    rows.t.push_back(t);
    rows.x.push_back(x);
    rows.y.push_back(y);
    if (!given.alpha.empty()) rows.alpha.push_back(a);
  }
  if (rows.t.size() < 4)
    return fail("need at least 4 distinct points, got " + std::to_string(rows.t.size()));
  return build_from_rows(std::move(rows), name, error, cruise_speed_mps);
}

}  // namespace skid
