#include "runtime/tool_cli.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "skid/check.hpp"
#include "skid/text_file.hpp"

namespace skid {

void report(const char* tool, const char* fmt, ...) {
  char buf[4096];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  std::fprintf(stderr, "%s: %s\n", tool, printable_text(buf).c_str());
}

CLI::Validator bounded(double lo, double hi) {
  const std::string range = "[" + number_text(lo) + ", " + number_text(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        // strtod, not CLI11's conversion: it is what accepts "nan" and "inf", which must fail.
        const char* begin = s.c_str();
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(begin, &end);
        if (end == begin || *end != '\0') return "must be a number in " + range + ", got " + s;
        if (!std::isfinite(v) || errno == ERANGE)
          return "must be a finite number in " + range + ", got " + s;
        if (v < lo || v > hi) return "must be in " + range + ", got " + s;
        return "";
      },
      "in " + range);
}

std::string help_footer(const std::vector<std::pair<int, std::string>>& exit_codes,
                        const std::string& config_text) {
  std::string s = "Configuration:\n  " + config_text + "\n\nExit codes (sysexits.h):\n";
  for (const auto& [code, meaning] : exit_codes) {
    char line[16];
    std::snprintf(line, sizeof line, "  %-4d", code);
    s += line + meaning + "\n";
  }
  s += "\nNumbers must be finite and inside the range shown; output files are checked writable "
       "before the run starts.";
  return s;
}

int parse_flags(CLI::App& app, const char* tool, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version: printed on stdout
    report(tool, "%s (see --help)", e.what());
    return kExitUsage;
  }
  return -1;
}

bool check_writable(const std::string& path, std::string* error) {
  const auto fail = [&](const char* why) {
    *error = printable_text(path) + ": cannot write: " + why;
    return false;
  };
  if (path.empty()) return fail("empty path");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return fail("is a directory");
    // Opened as it will be, but neither truncated nor blocking (a FIFO without reader: ENXIO,
    // which the real open waits out).
    const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0 && errno != ENXIO) return fail(std::strerror(errno));
    if (fd >= 0) ::close(fd);
    return true;
  }
  if (errno != ENOENT) return fail(std::strerror(errno));  // ENOTDIR, EACCES on the way
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOCTTY | O_CLOEXEC, 0644);
  if (fd < 0) return fail(std::strerror(errno));  // missing folder, permission, read-only
  ::close(fd);
  ::unlink(path.c_str());
  return true;
}

int check_outputs(const char* tool,
                  const std::vector<std::pair<const char*, std::string>>& outputs) {
  for (const auto& [flag, path] : outputs) {
    if (path.empty()) continue;
    std::string error;
    if (!check_writable(path, &error)) {
      report(tool, "%s %s", flag, error.c_str());
      return kExitCantCreate;
    }
  }
  return 0;
}

int load_config(const std::vector<std::string>& files, const std::string& default_file,
                AppConfig* config, std::string* error) {
  std::vector<std::string> use = files;
  if (use.empty() && !default_file.empty()) use.push_back(default_file);
  for (const auto& f : use) {
    // Missing, unreadable, not a regular file (a directory, FIFO, /dev/zero) or too large: 66,
    // unread.
    std::string e_open;
    if (read_text_file(f, kMaxConfigFileBytes, nullptr, &e_open) != TextFileError::kNone) {
      *error = e_open;
      if (files.empty()) *error += " (the default without --config)";
      return kExitNoInput;
    }
    std::string e;
    if (!apply_config_file(f, config, &e)) {
      *error = e.find(f) == std::string::npos ? printable_text(f) + ": " + e : e;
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

int load_config_or_report(const char* tool, const std::vector<std::string>& files,
                          const std::string& default_file, AppConfig* config) {
  std::string error;
  const int rc = load_config(files, default_file, config, &error);
  if (rc == kExitNoInput) report(tool, "cannot read the configuration: %s", error.c_str());
  else if (rc != 0) report(tool, "invalid configuration: %s", error.c_str());
  return rc;
}

int make_trajectory_arg(const char* tool, const TrajectoryConfig& config,
                        std::unique_ptr<Trajectory>* trajectory) {
  std::string error;
  const bool builtin = find_trajectory_type(config.name) != nullptr;
  if (!builtin &&
      read_text_file(config.name, kMaxTrajectoryFileBytes, nullptr, &error) != TextFileError::kNone) {
    report(tool, "--trajectory %s", error.c_str());
    return kExitNoInput;
  }
  *trajectory = make_trajectory(config, &error);
  if (*trajectory) return 0;
  report(tool, "--trajectory %s: %s", config.name.c_str(), error.c_str());
  return builtin ? kExitConfig : kExitDataErr;
}

}  // namespace skid
