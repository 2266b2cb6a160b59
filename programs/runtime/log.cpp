#include "runtime/log.hpp"

#include <cerrno>
#include <cstdarg>
#include <cstring>

#include "skid/text_file.hpp"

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
  if (!file.empty()) {
    file_.reset(std::fopen(file.c_str(), "a"));
    if (!file_) error_ = printable_text(file) + ": cannot open for appending: " + std::strerror(errno);
  }
  if (!file_) file_.reset(stderr);
}

void Log::operator()(LogLevel level, const char* fmt, ...) {
  if (level < level_.load(std::memory_order_relaxed)) return;
  char buf[4096];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof buf, fmt, args);
  va_end(args);
  std::FILE* f = file_.get();
  std::fprintf(f, "%s [%s] %s\n", tool_, to_string(level), printable_text(buf).c_str());
  std::fflush(f);
}

}  // namespace skid
