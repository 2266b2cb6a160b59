// The one command-line convention of every installed tool (skid-nmpcd, skid-sim, skid-replay,
// skid-eval, skid-bench; docs/daemon.md, "Command line"):
// - exit codes from sysexits.h, one meaning each (kExit* below, listed by every --help);
// - every numeric flag finite and inside a documented range (bounded(): NaN, inf and values
//   outside are usage errors, 64);
// - every output file checked writable before the run starts (check_outputs(): 73), so a long
//   run never ends in a lost summary;
// - --config: missing, a directory or unreadable 66, invalid 78 (load_config());
// - every message one line "<tool>: ..." on stderr with non-printable bytes escaped (report()).
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "app_config/app_config.hpp"
#include "skid/trajectory.hpp"

namespace skid {

constexpr int kExitUsage = 64;       // EX_USAGE: bad flags or arguments
constexpr int kExitDataErr = 65;     // EX_DATAERR: an input file is readable but its data is bad
constexpr int kExitNoInput = 66;     // EX_NOINPUT: an input file is missing or cannot be read
constexpr int kExitSoftware = 70;    // EX_SOFTWARE: internal error; skid-replay: regression check
constexpr int kExitOsErr = 71;       // EX_OSERR: sockets
constexpr int kExitCantCreate = 73;  // EX_CANTCREAT: an output file cannot be written
constexpr int kExitConfig = 78;      // EX_CONFIG: invalid configuration

// One line "<tool>: <message>" on stderr; bytes that are not printable (control characters,
// invalid UTF-8) appear as \xNN, so an echoed value cannot move the cursor or forge a line.
void report(const char* tool, const char* fmt, ...) __attribute__((format(printf, 2, 3)));

// A numeric flag's rule: a finite number in [lo, hi]. Shown in --help as "in [lo, hi]".
CLI::Validator bounded(double lo, double hi);

// Text for the end of --help: the exit codes (each with what it means for this tool: pairs of
// code and meaning; the common meanings when empty), the config search path and a note.
std::string help_footer(const std::vector<std::pair<int, std::string>>& exit_codes,
                        const std::string& config_text);


// Parses the flags. -1: go on; otherwise the exit code (0 after --help / --version, 64 for bad
// flags, reported as one line naming the flag).
int parse_flags(CLI::App& app, const char* tool, int argc, char** argv);

// False and *error ("<path>: <reason>") when `path` cannot be written: a directory, a missing
// folder, no permission, a read-only file system. Neither truncates an existing file nor leaves a
// new one behind.
bool check_writable(const std::string& path, std::string* error);
// Each non-empty output path (flag name, path); 0 or kExitCantCreate, reported.
int check_outputs(const char* tool, const std::vector<std::pair<const char*, std::string>>& outputs);

// Applies the files in order on top of the built-in defaults; with no file, `default_file`
// (empty: none). Validates everything. Returns 0, kExitNoInput (a file is missing, a directory,
// unreadable or too large; named) or kExitConfig with *error naming the key.
int load_config(const std::vector<std::string>& files, const std::string& default_file,
                AppConfig* config, std::string* error);
// load_config(); 0 or its exit code, reported.
int load_config_or_report(const char* tool, const std::vector<std::string>& files,
                          const std::string& default_file, AppConfig* config);

// A trajectory named on the command line (--trajectory NAME|FILE); 0 or, reported: kExitNoInput
// (a file that is missing, a directory or unreadable), kExitDataErr (a file whose data is bad) or
// kExitConfig (a built-in whose parameters the configuration makes invalid).
int make_trajectory_arg(const char* tool, const TrajectoryConfig& config,
                        std::unique_ptr<Trajectory>* trajectory);

}  // namespace skid
