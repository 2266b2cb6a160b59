// Reference trajectories from files (CSV `t,x,y[,alpha]` or TUM), interpolated by natural cubic
// splines (C2) with analytic rates.
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "skid/trajectory.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace {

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

struct Rows {
  std::vector<double> t, x, y, alpha;  // alpha empty when the file has none
  bool oriented = false;  // TUM: some quaternion is not the identity
};

class SplineTrajectory final : public Trajectory {
 public:
  SplineTrajectory(const Rows& rows, std::string name) : name_(std::move(name)) {
    const double t0 = rows.t.front();
    for (double t : rows.t) t_.push_back(t - t0);  // the file starts at t = 0
    px_ = rows.x;
    py_ = rows.y;
    x_ = NaturalSpline(t_, rows.x);
    y_ = NaturalSpline(t_, rows.y);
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
      heading_from_motion(i, b, xd, yd, xdd, ydd, &alpha, &alphad);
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
  const std::string& name() const override { return name_; }

 private:
  static constexpr int kSub = 8;  // heading reference points per knot interval

  void locate(double t, size_t* i, double* h, double* b) const {
    const auto it = std::upper_bound(t_.begin(), t_.end(), t);
    size_t k = static_cast<size_t>(it - t_.begin());
    k = std::min(std::max<size_t>(k, 1), t_.size() - 1);
    *i = k - 1;
    *h = t_[k] - t_[k - 1];
    *b = (t - t_[k - 1]) / *h;
  }

  // Heading = direction of motion of the spline, taken modulo pi: where the motion reverses (a
  // file that backs up, or the spline overshooting around a stop) the heading stays continuous
  // and the signed speed goes negative instead of the heading flipping by pi. A coarse table of
  // the heading (kSub points per interval) picks the branch at query time.
  // Where the path is not moving (a standstill in the data, or the spline nearly at rest) the
  // derivative says nothing: a natural spline rings around repeated rows and may even move
  // backwards, so its direction there can be anything. The heading at rest is the direction of
  // the next motion (the chord to the first row that has moved away), or of the last motion at
  // the end. The chord at the start fixes which way is forward: the platform starts facing the
  // way the path leaves, whatever the spline does at zero speed.
  void build_heading_table() {
    const size_t n = t_.size(), n_int = n - 1;
    double extent = 0.0;
    for (size_t k = 1; k < n; ++k)
      extent = std::max(extent, std::hypot(px_[k] - px_[0], py_[k] - py_[0]));
    // Rows closer than this count as one standstill; the chord that gives the direction of
    // motion is at least move_m long (short chords point wherever the logged noise does).
    const double rest_m = 1e-6 * extent, move_m = 1e-3 * extent;
    rest_.assign(n_int, false);
    for (size_t i = 0; i < n_int; ++i)
      rest_[i] = std::hypot(px_[i + 1] - px_[i], py_[i + 1] - py_[i]) <= rest_m;
    // Direction of the motion next after row k (or the last one before it, at the end).
    auto motion_dir = [&](size_t k) {
      for (size_t j = k + 1; j < n; ++j)
        if (std::hypot(px_[j] - px_[k], py_[j] - py_[k]) > move_m)
          return std::atan2(py_[j] - py_[k], px_[j] - px_[k]);
      for (size_t j = k; j-- > 0;)
        if (std::hypot(px_[k] - px_[j], py_[k] - py_[j]) > move_m)
          return std::atan2(py_[k] - py_[j], px_[k] - px_[j]);
      return 0.0;  // the path never moves
    };
    std::vector<double> raw(n_int * kSub + 1), speed(raw.size());
    for (size_t g = 0; g < raw.size(); ++g) {
      const size_t i = std::min(g / kSub, n_int - 1);
      const double b = static_cast<double>(g - i * kSub) / kSub;
      double v, xd, yd, dd;
      x_.eval(i, t_[i + 1] - t_[i], b, &v, &xd, &dd);
      y_.eval(i, t_[i + 1] - t_[i], b, &v, &yd, &dd);
      raw[g] = std::atan2(yd, xd);
      speed[g] = std::hypot(xd, yd);
    }
    const double vmax = *std::max_element(speed.begin(), speed.end());
    rest_speed_mps_ = 1e-3 * vmax;
    table_.assign(raw.size(), 0.0);
    double last = motion_dir(0);  // forward = the way the path leaves its start
    for (size_t g = 0; g < raw.size(); ++g) {
      const size_t i = std::min(g / kSub, n_int - 1);
      if (rest_[i]) {
        last = g == 0 ? last : near_mod_pi(motion_dir(i), last);
      } else if (speed[g] > rest_speed_mps_) {
        last = near_mod_pi(raw[g], last);
      }
      table_[g] = last;
    }
  }

  void heading_from_motion(size_t i, double b, double xd, double yd, double xdd, double ydd,
                           double* alpha, double* alphad) const {
    const size_t g = std::min(i * kSub + static_cast<size_t>(b * kSub), table_.size() - 1);
    const double v2 = xd * xd + yd * yd;
    if (!rest_[i] && v2 > rest_speed_mps_ * rest_speed_mps_ && v2 > 0.0) {
      *alpha = near_mod_pi(std::atan2(yd, xd), table_[g]);
      *alphad = (xd * ydd - yd * xdd) / v2;
    } else {
      *alpha = table_[g];
      *alphad = 0.0;
    }
  }

  std::string name_;
  std::vector<double> t_;
  NaturalSpline x_, y_, alpha_;
  bool has_alpha_ = false;
  std::vector<double> px_, py_;  // the rows' positions
  std::vector<bool> rest_;       // per knot interval: the rows do not move
  std::vector<double> table_;
  double rest_speed_mps_ = 0.0;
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
  explicit Parser(const std::string& path) : path_(path) {}

  bool fail(int line, const std::string& msg, std::string* error) const {
    if (error) *error = path_ + ":" + std::to_string(line) + ": " + msg;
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
    enum class Format { kUnknown, kCsv, kCsvAlpha, kTum } fmt = Format::kUnknown;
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
          } else {
            return fail(line, "expected the CSV header 't,x,y' or 't,x,y,alpha', got '" + s + "'",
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
      } else {
        const size_t n = fmt == Format::kCsvAlpha ? 4 : 3;
        if (!row(split_csv(s), n, line, &v, error)) return false;
        t = v[0], x = v[1], y = v[2];
        if (n == 4) a = v[3];
      }
      if (!rows->t.empty() && !(t > rows->t.back())) {
        std::ostringstream m;
        m.precision(17);
        m << "time " << t << " does not increase (previous row: " << rows->t.back()
          << "); times must strictly increase";
        return fail(line, m.str(), error);
      }
      rows->t.push_back(t);
      rows->x.push_back(x);
      rows->y.push_back(y);
      if (fmt != Format::kCsv) rows->alpha.push_back(a);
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

}  // namespace

std::unique_ptr<Trajectory> load_trajectory_file(const std::string& path, std::string* error) {
  // Only a regular file of bounded size: a FIFO or /dev/zero is refused unread.
  std::string text, e;
  if (read_text_file(path, kMaxTrajectoryFileBytes, &text, &e) != TextFileError::kNone) {
    if (error) *error = "trajectory file " + e;
    return nullptr;
  }
  std::istringstream in(text);
  Rows rows;
  if (!Parser(path).parse(in, &rows, error)) return nullptr;
  return std::make_unique<SplineTrajectory>(rows, path);
}

}  // namespace skid
