#include "daemon_io.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>

namespace skid {

namespace {
bool file_exists(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

// The folder named in kBuildTreeConfigFile beside the running executable; empty when there is
// none (an installed binary).
std::string build_tree_config_dir() {
  char exe[4096];
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) return "";
  std::string dir(exe, static_cast<std::size_t>(n));
  dir.resize(dir.rfind('/') + 1);
  std::ifstream f(dir + kBuildTreeConfigFile);
  std::string line;
  if (!f || !std::getline(f, line)) return "";
  return line;
}
}  // namespace

std::string default_config_path(const std::string& name) {
  const std::string build_dir = build_tree_config_dir();
  if (!build_dir.empty() && file_exists(build_dir + "/" + name)) return build_dir + "/" + name;
  return std::string(kSystemConfigDir) + "/" + name;
}

int load_config(const std::vector<std::string>& files, const std::string& default_file,
                AppConfig* config, std::string* error) {
  std::vector<std::string> use = files;
  if (use.empty() && !default_file.empty()) use.push_back(default_file);
  for (const auto& f : use) {
    if (!file_exists(f)) {
      *error = f + ": cannot read the file";
      if (files.empty()) *error += " (the default without --config)";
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

}  // namespace skid
