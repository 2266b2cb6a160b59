// Log output of skid-nmpcd, skid-sim and skid-replay. Log: levelled lines "<tool> [<level>] ..."
// to a file or stderr, flushed per line (the daemon's slow thread; never the real-time loop).
// report() (tool_cli.hpp): one line "<tool>: ..." on stderr, for start-up errors and the tools'
// own reports. Both escape non-printable bytes (printable_text).
#pragma once
#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "runtime/tool_cli.hpp"

namespace skid {

enum class LogLevel { kTrace, kDebug, kInfo, kWarn, kError, kOff };
// trace | debug | info | warn | error | off; anything else: info.
LogLevel parse_log_level(const std::string& name);
const char* to_string(LogLevel level);

class Log {
 public:
  // `file` empty: stderr. A file that cannot be opened for appending is an error, not a silent
  // fall-back to stderr: ok() is false and error() says why (the daemon exits 73 at start).
  Log(const char* tool, LogLevel level, const std::string& file);
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  void operator()(LogLevel level, const char* fmt, ...) __attribute__((format(printf, 3, 4)));
  // From any thread (a reload of daemon.status.log_level).
  void set_level(LogLevel level) { level_.store(level, std::memory_order_relaxed); }

 private:
  struct Close {
    void operator()(std::FILE* f) const {
      if (f != stderr) std::fclose(f);
    }
  };
  const char* tool_;
  std::atomic<LogLevel> level_;
  std::unique_ptr<std::FILE, Close> file_;
  std::string error_;
};

// A file from std::fopen, closed when it goes out of scope (the tools' CSV logs).
struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using UniqueFile = std::unique_ptr<std::FILE, FileCloser>;

}  // namespace skid
