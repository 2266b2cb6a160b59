#include "daemon_io.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>

namespace skid {

namespace {
bool file_exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}
}  // namespace

std::string default_config_path(const std::string& name) {
  if (const char* dir = std::getenv("SKID_CONFIG_DIR")) {
    const std::string p = std::string(dir) + "/" + name;
    if (file_exists(p)) return p;
  }
#ifdef SKID_SOURCE_DIR
  {
    const std::string p = std::string(SKID_SOURCE_DIR) + "/config/" + name;
    if (file_exists(p)) return p;
  }
#endif
  const std::string p = "/etc/skid-nmpc/" + name;
  if (file_exists(p)) return p;
  return "";
}

int load_config(const std::vector<std::string>& files, const std::string& default_file,
                AppConfig* config, std::string* error) {
  std::vector<std::string> use = files;
  if (use.empty() && !default_file.empty()) use.push_back(default_file);
  for (const auto& f : use) {
    if (!file_exists(f)) {
      *error = f + ": cannot read the file";
      return kExitNoInput;
    }
    std::string e;
    if (!apply_config_file(f, config, &e)) {
      *error = e.find(f) == std::string::npos ? f + ": " + e : e;
      return kExitConfig;
    }
  }
  std::string e;
  if (!validate(*config, &e)) {
    *error = "config: " + e;
    return kExitConfig;
  }
  return 0;
}

SafetyParams safety_params(const AppConfig& c) {
  SafetyParams s = c.daemon;  // the SafetyParams part of DaemonParams
  // Never faster than the tighter of the OCP's acceleration bounds.
  const double du = std::min(-c.ocp.du_min.maxCoeff(), c.ocp.du_max.minCoeff());
  if (du > 0.0) s.decel_rad_s2 = std::min(s.decel_rad_s2, du);
  return s;
}

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') {
      o += '\\';
      o += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", ch);
      o += b;
    } else {
      o += ch;
    }
  }
  return o + "\"";
}

std::string json_latency(const LatencyHistogram& h) {
  return "{\"median\": " + json_number(h.median()) + ", \"p99\": " + json_number(h.percentile(0.99)) +
         ", \"p999\": " + json_number(h.percentile(0.999)) + ", \"max\": " + json_number(h.max_us()) +
         ", \"count\": " + std::to_string(h.count()) + "}";
}

std::string json_error_stats(const ErrorStats& e) {
  return "{\"avg\": " + json_number(e.avg()) + ", \"rms\": " + json_number(e.rms()) +
         ", \"max\": " + json_number(e.max()) + ", \"count\": " + std::to_string(e.count()) + "}";
}

std::string json_counts(const protocol::RejectCounters& c) {
  std::string o = "{\"received\": " + std::to_string(c.received()) +
                  ", \"accepted\": " + std::to_string(c.accepted()) +
                  ", \"rejected_total\": " + std::to_string(c.rejected()) + ", \"rejected\": {";
  for (int i = 1; i < protocol::kNumRejectReasons; ++i) {
    if (i > 1) o += ", ";
    const auto r = static_cast<protocol::RejectReason>(i);
    o += json_string(protocol::to_string(r)) + ": " + std::to_string(c[r]);
  }
  return o + "}}";
}

bool write_text_file(const std::string& path, const std::string& text, std::string* error) {
  std::ofstream f(path);
  if (!f) {
    if (error) *error = "cannot write " + path;
    return false;
  }
  f << text;
  f.close();
  if (!f) {
    if (error) *error = "error writing " + path;
    return false;
  }
  return true;
}

}  // namespace skid
