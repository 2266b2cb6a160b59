// A recorded VSLAM error series (docs/vslam-error.md): the CSV reader and the looped lookup.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>
#include <vector>

#include "skid/check.hpp"
#include "skid/plant_vslam_error.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

bool parse_double(const std::string& tok, double* v) {
  const std::string t = trim(tok);
  if (t.empty()) return false;
  const char* b = t.data();
  const char* e = b + t.size();
  if (*b == '+') ++b;  // from_chars takes no leading '+'
  const auto res = std::from_chars(b, e, *v);
  return res.ec == std::errc() && res.ptr == e && std::isfinite(*v);
}

}  // namespace

double VslamErrorSeries::period_s() const {
  const size_t n = t_s.size();
  if (n < 2) return 0.0;
  const double span = t_s.back() - t_s.front();
  return span + span / static_cast<double>(n - 1);
}

Vec3 VslamErrorSeries::at(double t) const {
  const size_t n = t_s.size();
  if (n == 0) return Vec3::Zero();
  if (n == 1) return Vec3(dx_m[0], dy_m[0], dalpha_rad[0]);
  const double period = period_s();
  double u = std::fmod(t, period);
  if (u < 0.0) u += period;
  u += t_s.front();
  // Row i with t_s[i] <= u < t_s[i + 1]; past the last row the segment joins the last to the first.
  const auto it = std::upper_bound(t_s.begin(), t_s.end(), u);
  const size_t i = it == t_s.begin() ? 0 : static_cast<size_t>(it - t_s.begin()) - 1;
  const size_t j = i + 1 < n ? i + 1 : 0;
  const double t0 = t_s[i];
  const double t1 = i + 1 < n ? t_s[i + 1] : t_s.front() + period;
  const double b = std::clamp((u - t0) / (t1 - t0), 0.0, 1.0);
  return Vec3(dx_m[i] + b * (dx_m[j] - dx_m[i]), dy_m[i] + b * (dy_m[j] - dy_m[i]),
              dalpha_rad[i] + b * (dalpha_rad[j] - dalpha_rad[i]));
}

bool parse_vslam_error(const std::string& text, VslamErrorSeries* series, std::string* error) {
  VslamErrorSeries s;
  bool header = false;
  size_t line_no = 0, pos = 0;
  auto fail = [&](const std::string& m) {
    if (error) *error = "line " + std::to_string(line_no) + ": " + m;
    return false;
  };
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = trim(text.substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      std::string h;
      for (char ch : line) if (ch != ' ' && ch != '\t') h += ch;
      if (h != "t,dx,dy,dalpha") {
        return fail("expected the header t,dx,dy,dalpha, got '" + printable_text(line.substr(0, 60)) +
                    "'");
      }
      header = true;
      continue;
    }
    std::vector<std::string> toks;
    for (size_t b = 0;;) {
      const size_t comma = line.find(',', b);
      toks.push_back(line.substr(b, comma == std::string::npos ? std::string::npos : comma - b));
      if (comma == std::string::npos) break;
      b = comma + 1;
    }
    if (toks.size() != 4) {
      return fail("expected 4 columns (t,dx,dy,dalpha), got " + std::to_string(toks.size()));
    }
    double v[4];
    for (int c = 0; c < 4; ++c) {
      if (!parse_double(toks[c], &v[c])) {
        return fail("column " + std::to_string(c + 1) + ": expected a finite number, got '" +
                    printable_text(trim(toks[c]).substr(0, 40)) + "'");
      }
    }
    if (!s.t_s.empty() && !(v[0] > s.t_s.back())) {
      return fail("t must strictly increase (" + number_text(v[0]) + " after " +
                  number_text(s.t_s.back()) + ")");
    }
    s.t_s.push_back(v[0]);
    s.dx_m.push_back(v[1]);
    s.dy_m.push_back(v[2]);
    s.dalpha_rad.push_back(v[3]);
  }
  if (!header) return fail("no header t,dx,dy,dalpha");
  if (s.t_s.size() < 2) {
    return fail("expected at least 2 rows, got " + std::to_string(s.t_s.size()));
  }
  *series = std::move(s);
  return true;
}

bool read_vslam_error_file(const std::string& path, VslamErrorSeries* series, std::string* error) {
  std::string text, e;
  if (read_text_file(path, kMaxTrajectoryFileBytes, &text, &e) != TextFileError::kNone) {
    if (error) *error = e;
    return false;
  }
  if (!parse_vslam_error(text, series, &e)) {
    if (error) *error = printable_text(path) + ": " + e;
    return false;
  }
  return true;
}

}  // namespace skid
