// The one command-line convention (programs/runtime/tool_cli.hpp, docs/daemon.md "Command line")
// over
// every installed tool as a process: one table of (tool, arguments, exit code, a substring of
// the output). Each rule has a row for each tool it applies to: sysexits codes, NaN / infinity /
// out-of-range rejected for every numeric flag, every output checked writable before the run
// (73), --config missing / a directory / unreadable (66) and invalid (78), --help with exit
// codes, config search path and defaults, --version. Every row also checks that no raw control
// byte reaches the output (echoed values are escaped).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <ostream>
#include <fstream>
#include <string>
#include <vector>

#include "runtime/tool_cli.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace {

// The scratch folder of this process (files written once, in main's environment below).
const std::string& dir() {
  static const std::string d = ::testing::TempDir() + "skid_cli" + std::to_string(::getpid()) + "/";
  return d;
}

struct Row {
  std::string tool;               // the executable's name
  std::vector<std::string> args;  // after the executable
  int exit_code;
  std::string substring;  // must occur in stdout + stderr
  bool needs_non_root = false;  // a permission case (root reads everything)
};

// The row in test names (ctest lists it): the tool and its arguments, paths cut to their file
// name and anything but [A-Za-z0-9.=-] as '_', so that names stay plain text.
void PrintTo(const Row& row, std::ostream* os) {
  std::string text = row.tool;
  for (const std::string& a : row.args) {
    text += ' ';
    const std::size_t slash = a.rfind('/');
    text += slash == std::string::npos || slash + 1 == a.size() ? a : a.substr(slash + 1);
  }
  for (char& c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (!std::isalnum(u) && c != '.' && c != '=' && c != '-' && c != ' ') c = '_';
  }
  *os << text;
}

std::string exe(const std::string& tool) {
  return std::string(SKID_BINARY_DIR) + "/bin/" + tool;
}

struct Outcome {
  int exit_code = -1;
  std::string output;
};

// Runs without a shell (arguments with control bytes are passed as they are), under timeout(1).
Outcome run(const Row& row) {
  std::vector<std::string> argv = {"timeout", "-s", "KILL", "60", exe(row.tool)};
  argv.insert(argv.end(), row.args.begin(), row.args.end());
  int fds[2];
  Outcome o;
  if (::pipe(fds) != 0) return o;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(fds[1], 1);
    ::dup2(fds[1], 2);
    ::close(fds[0]);
    std::vector<char*> a;
    for (auto& s : argv) a.push_back(s.data());
    a.push_back(nullptr);
    ::execvp(a[0], a.data());
    ::_exit(127);
  }
  ::close(fds[1]);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buf, sizeof buf)) > 0) o.output.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return o;
}

const std::vector<std::string> kTools = {"skid-nmpcd", "skid-sim", "skid-replay", "skid-eval",
                                         "skid-bench"};

// Arguments every row of a tool starts with (skid-replay's capture is positional).
std::vector<std::string> base(const std::string& tool) {
  if (tool == "skid-replay") return {dir() + "empty.pcap"};
  return {};
}

// Every numeric flag of every tool with a finite value outside its range.
struct NumericFlag {
  const char* tool;
  const char* flag;
  const char* out_of_range;
};
const NumericFlag kNumericFlags[] = {
    {"skid-nmpcd", "--duration-s", "-1"},
    {"skid-sim", "--duration-s", "-1"},
    {"skid-sim", "--log-rate-hz", "0"},
    {"skid-sim", "--pose-gap-at-s", "-5"},
    {"skid-sim", "--pose-gap-s", "1e8"},
    {"skid-replay", "--print-every-s", "-0.5"},
    {"skid-replay", "--max-duration-s", "-1"},
    {"skid-replay", "--max-gap-s", "0"},
    {"skid-replay", "--max-command-diff-rad-s", "-1"},
    {"skid-replay", "--stall-gap-s", "0"},
    {"skid-replay", "--stall-settle-s", "-1"},
    {"skid-eval", "--duration-s", "-1"},
    {"skid-eval", "--seed", "-3"},
    {"skid-eval", "--max-iter", "0"},
    {"skid-eval", "--control-rate-hz", "0.5"},
    {"skid-bench", "--cycles", "0"},
    {"skid-bench", "--ipopt-cycles", "-5"},
    {"skid-bench", "--seed", "-1"},
    {"skid-bench", "--max-iter", "-5"},
    {"skid-bench", "--qp-max-iter", "0"},
    {"skid-bench", "--qp-tol", "-1"},
};

// Output flags of each tool (a config key for the daemon's log file: its own rows).
struct OutputFlag {
  const char* tool;
  const char* flag;
};
const OutputFlag kOutputFlags[] = {
    {"skid-nmpcd", "--summary-json"}, {"skid-sim", "--summary-json"},
    {"skid-sim", "--log-csv"},        {"skid-sim", "--commands-csv"},
    {"skid-replay", "--summary-json"}, {"skid-replay", "--commands-csv"},
    {"skid-eval", "--summary-json"},  {"skid-eval", "--log-csv"},
    {"skid-bench", "--csv"},
};

// What --help must show of each tool: its config search path and one default with its range.
struct HelpText {
  const char* tool;
  const char* config_path;
  const char* a_default;
};
const HelpText kHelp[] = {
    {"skid-nmpcd", "/etc/skid-nmpc/skid-nmpcd.yaml", "--duration-s FLOAT:in [0, 10000000]=0"},
    {"skid-sim", "/etc/skid-nmpc/skid-sim.yaml", "--log-rate-hz FLOAT:in [0.01, 100000]=100"},
    {"skid-replay", "/etc/skid-nmpc/skid-nmpcd.yaml", "--max-gap-s FLOAT:in [0.001, 86400]=5"},
    {"skid-eval", "no file is read without --config", "--trajectory TEXT=circle,lemniscate,multi-lemniscate"},
    {"skid-bench", "no file is read without --config", "--cycles INT:in [1, 1000000000]=1000000"},
};

std::vector<Row> table() {
  const std::string d = dir();
  std::vector<Row> rows;
  const auto add = [&](const std::string& tool, std::vector<std::string> args, int code,
                       const std::string& substring, bool needs_non_root = false) {
    std::vector<std::string> a = base(tool);
    a.insert(a.end(), args.begin(), args.end());
    rows.push_back({tool, a, code, substring, needs_non_root});
  };
  for (const std::string& t : kTools) {
    // --version, --help.
    add(t, {"--version"}, 0, t + " ");
    add(t, {"--version"}, 0, "(git ");
    add(t, {"--help"}, 0, "Exit codes (sysexits.h):");
    for (const char* code : {"  64  usage", "  66  ", "  73  ", "  78  invalid"})
      add(t, {"--help"}, 0, code);
    // Usage.
    add(t, {"--no-such-flag"}, kExitUsage, "--no-such-flag");
    add(t, {"--config"}, kExitUsage, "--config");
    // --config: missing, a directory, on a path through a file, unreadable -> 66.
    add(t, {"--config", d + "missing.yaml"}, kExitNoInput, "missing.yaml: cannot open: No such file");
    add(t, {"--config", d + "dir"}, kExitNoInput, "not a regular file (directory)");
    add(t, {"--config", d + "plain.txt/x.yaml"}, kExitNoInput, "Not a directory");
    add(t, {"--config", d + "unreadable.yaml"}, kExitNoInput, "Permission denied", true);
    add(t, {"--config", "/dev/zero"}, kExitNoInput, "not a regular file (character device)");
    // ... invalid -> 78, naming the key.
    add(t, {"--config", d + "unknown_key.yaml"}, kExitConfig, "unknown key 'nosuch_section'");
    add(t, {"--config", d + "two_docs.yaml"}, kExitConfig, "must be one YAML document, got 2");
    add(t, {"--config", d + "bad_value.yaml"}, kExitConfig, "sim.duration_s");
    // Raw bytes in an echoed key and in an echoed path come out escaped.
    add(t, {"--config", d + "binary_key.yaml"}, kExitConfig, "unknown key '\\x1b[2Jevil\\x07'");
    add(t, {"--config", d + "esc\x1b[31m\x01.yaml"}, kExitNoInput, "esc\\x1b[31m\\x01.yaml");
  }
  for (const HelpText& h : kHelp) {
    add(h.tool, {"--help"}, 0, h.config_path);
    add(h.tool, {"--help"}, 0, h.a_default);
  }
  for (const NumericFlag& f : kNumericFlags) {
    for (const char* v : {"nan", "inf", "-inf", "1e400"})
      add(f.tool, {f.flag, v}, kExitUsage, std::string(f.flag) + ": must be a finite number in [");
    add(f.tool, {f.flag, f.out_of_range}, kExitUsage, std::string(f.flag) + ": must be in [");
    add(f.tool, {f.flag, "12abc"}, kExitUsage, std::string(f.flag) + ": must be a number in [");
  }
  for (const OutputFlag& f : kOutputFlags) {
    add(f.tool, {f.flag, d + "nodir/out"}, kExitCantCreate, std::string(f.flag) + " " + d + "nodir/out: cannot write");
    add(f.tool, {f.flag, d + "dir"}, kExitCantCreate, "cannot write: is a directory");
    add(f.tool, {f.flag, d + "plain.txt/out"}, kExitCantCreate, "cannot write: Not a directory");
  }
  // The daemon's log file: at start (and in --check-config), never a silent fall-back to stderr.
  add("skid-nmpcd", {"--config", d + "log_file.yaml"}, kExitCantCreate, "daemon.status.log_file");
  add("skid-nmpcd", {"--config", d + "log_file.yaml", "--check-config"}, kExitCantCreate, "nodir/daemon.log: cannot write");
  // Tool-specific usage and data rules.
  add("skid-replay", {"--config", d + "unknown_key.yaml"}, kExitConfig, "nosuch_section");
  rows.push_back({"skid-replay", {}, kExitUsage, "pcap is required"});
  rows.push_back({"skid-replay", {d + "missing.pcap"}, kExitNoInput, "missing.pcap: No such file"});
  rows.push_back({"skid-replay", {d + "dir"}, kExitNoInput, "is a directory"});
  rows.push_back({"skid-replay", {d + "plain.txt"}, kExitDataErr, "unknown file format"});
  add("skid-bench", {"--backends", ""}, kExitUsage, "--backends: each entry must be rti or ipopt, got ''");
  add("skid-bench", {"--backends", "rti,fast"}, kExitUsage, "got 'fast'");
  add("skid-bench", {"--backends", "rti,"}, kExitUsage, "got ''");
  add("skid-eval", {"--trajectory", ","}, kExitUsage, "--trajectory: must name at least one");
  for (const char* t : {"skid-eval", "skid-bench"}) {
    add(t, {"--trajectory", d + "missing.csv"}, kExitNoInput, "missing.csv: cannot open");
    add(t, {"--trajectory", d + "dir"}, kExitNoInput, "not a regular file (directory)");
    add(t, {"--trajectory", d + "plain.txt"}, kExitDataErr, "--trajectory " + d + "plain.txt");
  }
  return rows;
}

// The files the rows name.
class Files : public ::testing::Environment {
 public:
  void SetUp() override {
    const std::string d = dir();
    ::mkdir(d.c_str(), 0755);
    ::mkdir((d + "dir").c_str(), 0755);
    std::ofstream(d + "plain.txt") << "this is no capture, config or trajectory\n";
    std::ofstream(d + "empty.pcap") << "";
    std::ofstream(d + "unknown_key.yaml") << "nosuch_section: {a: 1}\n";
    std::ofstream(d + "two_docs.yaml") << "sim: {duration_s: 1}\n---\nsim: {duration_s: 2}\n";
    std::ofstream(d + "bad_value.yaml") << "sim: {duration_s: -4}\n";
    std::ofstream(d + "binary_key.yaml") << "\x1b[2Jevil\x07: 1\n";
    std::ofstream(d + "log_file.yaml") << "daemon: {status: {log_file: " << d << "nodir/daemon.log}}\n";
    std::ofstream(d + "unreadable.yaml") << "sim: {duration_s: 1}\n";
    ::chmod((d + "unreadable.yaml").c_str(), 0);
  }
};
const auto* const kFiles = ::testing::AddGlobalTestEnvironment(new Files);

class Cli : public ::testing::TestWithParam<Row> {};

TEST_P(Cli, ExitCodeAndMessage) {
  const Row& row = GetParam();
  if (row.needs_non_root && ::geteuid() == 0) GTEST_SKIP() << "root reads a mode-000 file";
  const Outcome o = run(row);
  std::string cmd = row.tool;
  for (const auto& a : row.args) cmd += " '" + printable_text(a) + "'";
  EXPECT_EQ(o.exit_code, row.exit_code) << cmd << "\n" << printable_text(o.output);
  EXPECT_NE(o.output.find(row.substring), std::string::npos)
      << cmd << "\nexpected: " << printable_text(row.substring) << "\nin: " << printable_text(o.output);
  // No raw bytes: the output is the escaped text of itself (newlines apart).
  for (char c : o.output) {
    const auto u = static_cast<unsigned char>(c);
    ASSERT_TRUE(u == '\n' || u >= 0x20) << cmd << ": raw byte " << int(u) << " in " << printable_text(o.output);
  }
}

std::string row_name(const ::testing::TestParamInfo<Row>& info) {
  std::string n = std::to_string(info.index) + "_" + info.param.tool + "_" + std::to_string(info.param.exit_code);
  for (char& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
}

INSTANTIATE_TEST_SUITE_P(AllTools, Cli, ::testing::ValuesIn(table()), row_name);

// The pieces the tools share, without a process.
TEST(ToolCli, BoundedRejectsNonFiniteAndOutOfRange) {
  CLI::Validator v = bounded(0.0, 10.0);
  for (std::string s : {"0", "10", "5.5", "1e1"}) EXPECT_EQ(v(s), "") << s;
  for (std::string s : {"nan", "-nan", "inf", "-inf", "1e400", "-0.001", "10.5", "", "3x"})
    EXPECT_NE(v(s), "") << s;
}

TEST(ToolCli, CheckWritableNeitherTruncatesNorLeavesAFile) {
  const std::string d = dir();
  std::string e;
  const std::string existing = d + "keep.txt";
  std::ofstream(existing) << "content";
  EXPECT_TRUE(check_writable(existing, &e)) << e;
  std::ifstream in(existing);
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "content");
  const std::string fresh = d + "fresh.txt";
  EXPECT_TRUE(check_writable(fresh, &e)) << e;
  struct stat st;
  EXPECT_NE(::stat(fresh.c_str(), &st), 0);  // not left behind
  EXPECT_FALSE(check_writable(d + "dir", &e));
  EXPECT_NE(e.find("is a directory"), std::string::npos) << e;
}

TEST(ToolCli, PrintableTextEscapesControlBytesAndBadUtf8Only) {
  EXPECT_EQ(printable_text("plain text 1.5"), "plain text 1.5");
  EXPECT_EQ(printable_text("caf\xc3\xa9 \xe2\x82\xac"), "caf\xc3\xa9 \xe2\x82\xac");  // é, €
  EXPECT_EQ(printable_text("a\x1b[2Jb\n\t\x7f"), "a\\x1b[2Jb\\x0a\\x09\\x7f");
  EXPECT_EQ(printable_text("\xc2\x9b"), "\\xc2\\x9b");   // C1 control (CSI)
  EXPECT_EQ(printable_text("\xc0\xaf"), "\\xc0\\xaf");   // overlong '/'
  EXPECT_EQ(printable_text("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // surrogate
  EXPECT_EQ(printable_text("\xe2\x82"), "\\xe2\\x82");   // cut sequence
  const std::string once = printable_text("x\x01y");
  EXPECT_EQ(printable_text(once), once);  // idempotent
}

}  // namespace
}  // namespace skid
