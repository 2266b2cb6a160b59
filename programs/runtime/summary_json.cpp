#include "runtime/summary_json.hpp"

#include <cstdio>
#include <fstream>

namespace skid {

LatencySummary summarize(const LatencyHistogram& h) {
  LatencySummary s;
  s.median = h.median();
  s.p99 = h.percentile(0.99);
  s.p999 = h.percentile(0.999);
  s.max = h.max_us();
  s.count = h.count();
  return s;
}

Json json_latency(const LatencySummary& s) {
  return Json{{"median", s.median}, {"p99", s.p99}, {"p999", s.p999}, {"max", s.max}, {"count", s.count}};
}

Json json_cdf(const LatencyHistogram& h) {
  Json rows = Json::array();
  const std::string csv = h.cdf_csv();
  size_t pos = csv.find('\n');  // past the header row
  while (pos != std::string::npos && pos + 1 < csv.size()) {
    double t_us = 0.0, share = 0.0;
    if (std::sscanf(csv.c_str() + pos + 1, "%lf,%lf", &t_us, &share) == 2)
      rows.push_back(Json::array({t_us, share}));
    pos = csv.find('\n', pos + 1);
  }
  return rows;
}

Json json_error_stats(const ErrorStats& e) {
  return Json{{"avg", e.avg()}, {"rms", e.rms()}, {"max", e.max()}, {"count", e.count()}};
}

Json json_counts(const protocol::RejectCounters& c) {
  Json rejected = Json::object();
  for (int i = 1; i < protocol::kNumRejectReasons; ++i) {
    const auto r = static_cast<protocol::RejectReason>(i);
    rejected[protocol::to_string(r)] = c[r];
  }
  return Json{{"received", c.received()}, {"accepted", c.accepted()},
              {"rejected_total", c.rejected()}, {"rejected", rejected}};
}

// Invalid UTF-8 (a file name in a trajectory name) is replaced, never thrown at exit.
std::string json_text(const Json& j) { return j.dump(2, ' ', false, Json::error_handler_t::replace); }

bool write_json_file(const std::string& path, const Json& j, std::string* error) {
  std::ofstream f(path);
  if (!f) {
    if (error) *error = "cannot write " + path;
    return false;
  }
  f << json_text(j) << '\n';
  f.close();
  if (!f) {
    if (error) *error = "error writing " + path;
    return false;
  }
  return true;
}

}  // namespace skid
