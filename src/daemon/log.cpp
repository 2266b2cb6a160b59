#include "log.hpp"

#include <cstdarg>

namespace skid {

namespace {
constexpr const char* kLevelNames[] = {"trace", "debug", "info", "warn", "error", "off"};
}  // namespace

LogLevel parse_log_level(const std::string& name) {
  for (int i = 0; i <= static_cast<int>(LogLevel::kOff); ++i)
    if (name == kLevelNames[i]) return static_cast<LogLevel>(i);
  return LogLevel::kInfo;
}

const char* to_string(LogLevel level) { return kLevelNames[static_cast<int>(level)]; }

Log::Log(const char* tool, LogLevel level, const std::string& file) : tool_(tool), level_(level) {
  if (!file.empty()) file_.reset(std::fopen(file.c_str(), "a"));
  if (!file_) file_.reset(stderr);
}

void Log::operator()(LogLevel level, const char* fmt, ...) {
  if (level < level_) return;
  std::FILE* f = file_.get();
  std::fprintf(f, "%s [%s] ", tool_, to_string(level));
  va_list args;
  va_start(args, fmt);
  std::vfprintf(f, fmt, args);
  va_end(args);
  std::fputc('\n', f);
  std::fflush(f);
}

void report(const char* tool, const char* fmt, ...) {
  std::fprintf(stderr, "%s: ", tool);
  va_list args;
  va_start(args, fmt);
  std::vfprintf(stderr, fmt, args);
  va_end(args);
  std::fputc('\n', stderr);
}

}  // namespace skid
