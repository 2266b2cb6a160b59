// skid-bench: the rti and ipopt backends side by side on the same trajectory and plant seed, in
// the closed loop of skid-eval (the daemon's cycle against the simulated plant, simulated time).
// Reports the cycle time (DaemonCore::cycle, wall clock) median / p99 / p99.9 / max / share under 1
// ms,
// the ratio of the medians and the tracking table; optionally the cycle-time CDF as CSV.
// Not a test: absolute times depend on the machine and its load; compare within one run.
//
// Exit codes (tool_cli.hpp, listed by --help): 0 ok, 64 bad flags, 65 a trajectory file's data,
// 66 a missing or unreadable file, 70 a run failed, 73 an output that cannot be written, 78 an
// invalid --config.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "daemon_core/closed_loop.hpp"
#include "skid/config.hpp"
#include "skid/rti.hpp"
#include "skid_version.hpp"
#include "runtime/tool_cli.hpp"

namespace {

struct Run {
  std::string backend;
  skid::ClosedLoopResult res;
  double control_rate_hz = 1000.0;
};

// A trajectory long enough for `duration_s` (laps added; the end would otherwise hold at rest).
std::unique_ptr<skid::Trajectory> long_trajectory(const skid::SkidConfig& c, double duration_s,
                                                   std::string* error) {
  skid::TrajectoryConfig t = c.trajectory;
  if (const skid::TrajectoryType* type = skid::find_trajectory_type(t.name)) {
    type->extend(&t, duration_s);
  }
  return skid::make_trajectory(t, error);
}

void print_runs(const std::vector<Run>& runs) {
  std::printf("\nCycle time [us] (the daemon's cycle: samples, estimator, modes, controller step, shaping; wall clock):\n");
  std::printf("%-10s %10s %9s %9s %9s %10s %11s\n", "backend", "cycles", "median", "p99", "p99.9",
              "max", "under 1 ms");
  for (const Run& r : runs) {
    const auto& h = r.res.cycle_time_us;
    std::printf("%-10s %10ld %9.1f %9.1f %9.1f %10.1f %10.3f%%\n", r.backend.c_str(), h.count(),
                h.median(), h.percentile(0.99), h.percentile(0.999), h.max_us(),
                100.0 * h.share_under(1000.0));
  }
  const Run* rti = nullptr;
  const Run* ipopt = nullptr;
  for (const Run& r : runs) {
    if (r.backend == "rti") rti = &r;
    if (r.backend == "ipopt") ipopt = &r;
  }
  if (rti && ipopt && rti->res.cycle_time_us.median() > 0) {
    const auto& a = rti->res.cycle_time_us;
    const auto& b = ipopt->res.cycle_time_us;
    std::printf("ratio ipopt/rti: median %.1fx, p99 %.1fx\n", b.median() / a.median(),
                b.percentile(0.99) / a.percentile(0.99));
  }
  std::printf("\nTracking (against ground truth; measured = against the estimated pose):\n");
  std::printf("%-10s %-18s %9s %9s %9s %9s %9s %9s %9s %5s %5s %9s\n", "backend", "trajectory",
              "pos avg", "pos RMS", "pos max", "meas RMS", "vel avg", "vel RMS", "max du",
              "fallb", "oob", "init us");
  std::printf("%-10s %-18s %9s %9s %9s %9s %9s %9s %9s %5s %5s %9s\n", "", "", "[cm]", "[cm]",
              "[cm]", "[cm]", "[mm/s]", "[mm/s]", "[rad/s2]", "", "", "");
  for (const Run& r : runs) {
    const auto& s = r.res;
    std::printf("%-10s %-18s %9.2f %9.2f %9.2f %9.2f %9.2f %9.2f %9.3f %5ld %5ld %9.0f\n",
                r.backend.c_str(), s.name.c_str(), 100 * s.position_error_m.avg(),
                100 * s.position_error_m.rms(), 100 * s.position_error_m.max(),
                100 * s.position_error_measured_m.rms(), 1000 * s.velocity_error_mps.avg(),
                1000 * s.velocity_error_mps.rms(), s.max_command_rate_rad_s2, s.fallbacks,
                s.commands_out_of_bounds, s.init_solve_time_us);
  }
  std::printf("\nQP of the real-time steps (rti; zero for ipopt): iterations per cycle, worst final "
              "residuals:\n");
  std::printf("%-10s %9s %12s %12s %12s\n", "backend", "iter/cyc", "stationarity", "primal", "mu");
  for (const Run& r : runs) {
    const auto& s = r.res;
    std::printf("%-10s %9.3f %12.3g %12.3g %12.3g\n", r.backend.c_str(),
                s.cycles > 0 ? double(s.qp_iterations) / s.cycles : 0.0, s.qp_max_res_stationarity,
                s.qp_max_res_primal, s.qp_max_mu);
  }
}

// The full-precision sums, to tell a change that only speeds the loop up from one that moves a
// result.
void print_digest(const std::vector<Run>& runs) {
  std::printf("\nDigest (full precision):\n");
  for (const Run& r : runs) {
    const auto& s = r.res;
    std::printf("%-10s pos avg %.17g rms %.17g max %.17g  vel avg %.17g rms %.17g  du %.17g\n",
                r.backend.c_str(), s.position_error_m.avg(), s.position_error_m.rms(),
                s.position_error_m.max(), s.velocity_error_mps.avg(),
                s.velocity_error_mps.rms(), s.max_command_rate_rad_s2);
  }
}

constexpr const char* kTool = "skid-bench";

// The command line; --max-iter, --qp-max-iter and --qp-tol left at -1 keep the configuration's.
struct Flags {
  long cycles = 1000000, ipopt_cycles = 20000;
  long seed = 1;
  std::string trajectory = "lemniscate", csv_path, backends = "rti,ipopt";
  std::vector<std::string> config_files;
  int max_iter = -1, qp_max_iter = -1;
  double qp_tol = -1.0;
  bool digest = false;
};

void add_flags(CLI::App& app, Flags* f) {
  using skid::bounded;
  app.add_option("--cycles", f->cycles, "control cycles of the rti run")
      ->check(bounded(1, 1e9))
      ->capture_default_str();
  app.add_option("--ipopt-cycles", f->ipopt_cycles, "control cycles of the ipopt run (~1.2 ms each)")
      ->check(bounded(0, 1e9))
      ->capture_default_str();
  app.add_option("--trajectory", f->trajectory, "circle | lemniscate | multi-lemniscate | FILE")
      ->capture_default_str();
  app.add_option("--seed", f->seed, "plant random seed")
      ->check(bounded(0.0, 1e15))
      ->capture_default_str();
  app.add_option("--config", f->config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--csv", f->csv_path, "write the cycle-time CDF (backend,t_us,share_faster)");
  app.add_option("--backends", f->backends, "comma list of rti, ipopt (order = table order)")
      ->capture_default_str();
  app.add_option("--max-iter", f->max_iter, "SQP / Ipopt iterations per cycle (default solver.max_iter)")
      ->check(bounded(1, 1000));
  app.add_option("--qp-max-iter", f->qp_max_iter,
                 "rti: interior-point iterations per QP (default solver.rti.qp_max_iter)")
      ->check(bounded(1, 1000));
  app.add_option("--qp-tol", f->qp_tol, "rti: QP tolerance (default solver.rti.qp_tol)")
      ->check(bounded(1e-14, 0.1));
  app.add_flag("--digest", f->digest,
               "print the tracking sums to 17 digits (to check a speed-up changes no result)");
  app.footer(skid::help_footer(
      {{0, "every run finished"},
       {skid::kExitUsage, "usage: unknown flag, missing value, number not finite or out of range, "
                          "an empty or unknown --backends entry, flags that make the configuration "
                          "invalid"},
       {skid::kExitDataErr, "the --trajectory file's data is bad"},
       {skid::kExitNoInput, "a --config or trajectory file is missing, a directory or unreadable"},
       {skid::kExitSoftware, "a run failed (its message says why)"},
       {skid::kExitCantCreate, "--csv cannot be written"},
       {skid::kExitConfig, "invalid --config (the message names the key)"}},
      "no file is read without --config: the built-in defaults (config/skid-nmpcd.yaml lists them "
      "with their comments); each --config is applied in order over them"));
}

// --backends as its entries, every one checked before any run starts; 0, or 64.
int parse_backends(const std::string& backends, std::vector<std::string>* list) {
  for (size_t pos = 0; pos <= backends.size();) {
    const size_t comma = std::min(backends.find(',', pos), backends.size());
    const std::string b = backends.substr(pos, comma - pos);
    if (b != "rti" && b != "ipopt") {
      skid::report(kTool, "--backends: each entry must be rti or ipopt, got '%s' in '%s'", b.c_str(),
                   backends.c_str());
      return skid::kExitUsage;
    }
    list->push_back(b);
    pos = comma + 1;
  }
  return 0;
}

// The configuration every run starts from: the --config files, then the flags (each run checks
// it with its backend and length); 0 or the exit code.
int configure(const Flags& f, skid::AppConfig* base) {
  if (const int rc = skid::load_config_or_report(kTool, f.config_files, "", base)) return rc;
  base->trajectory.name = f.trajectory;
  base->plant.seed = static_cast<uint64_t>(f.seed);
  if (f.max_iter > 0) base->solver.common.max_iter = f.max_iter;
  if (f.qp_max_iter > 0) base->solver.rti.qp_max_iter = f.qp_max_iter;
  if (f.qp_tol > 0) base->solver.rti.qp_tol = f.qp_tol;
  return 0;
}

// The trajectory made once before the long runs: a missing file is 66, not a failed run.
int check_trajectory(const skid::AppConfig& base) {
  std::unique_ptr<skid::Trajectory> t;
  return skid::make_trajectory_arg(kTool, base.trajectory, &t);
}

// --csv opened with its header (no flag: *csv stays null); 0, or 73.
int open_csv(const std::string& path, std::FILE** csv) {
  if (path.empty()) return 0;
  *csv = std::fopen(path.c_str(), "w");
  if (!*csv) {
    skid::report(kTool, "--csv %s: cannot write", path.c_str());
    return skid::kExitCantCreate;
  }
  std::fprintf(*csv, "backend,t_us,share_faster\n");
  return 0;
}

// With both backends, rti also runs over the ipopt window (same trajectory, seed and cycles)
// so that the tracking rows compare like with like.
void add_rti_window(const Flags& f, std::vector<std::string>* backends) {
  const auto listed = [&](const char* b) {
    return std::find(backends->begin(), backends->end(), b) != backends->end();
  };
  if (listed("rti") && listed("ipopt") && f.ipopt_cycles > 0 && f.ipopt_cycles < f.cycles)
    backends->push_back("rti-window");
}

// One backend's cycle-time CDF into --csv, each row led by the backend's name.
void write_cdf(std::FILE* csv, const std::string& backend, const skid::ClosedLoopResult& res) {
  const std::string cdf = res.cycle_time_us.cdf_csv();
  size_t pos = cdf.find('\n');  // skip the header row
  pos = pos == std::string::npos ? 0 : pos + 1;
  while (pos < cdf.size()) {
    const size_t end = cdf.find('\n', pos);
    const std::string line = cdf.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    if (!line.empty()) std::fprintf(csv, "%s,%s\n", backend.c_str(), line.c_str());
    if (end == std::string::npos) break;
    pos = end + 1;
  }
}

// Each backend's closed-loop run in order (a backend with no cycles is left out); the first
// that cannot run stops the bench: 0 or the exit code.
int run_backends(const skid::AppConfig& base, const Flags& f, const std::vector<std::string>& backends,
                 std::FILE* csv, std::vector<Run>* runs) {
  std::string error;
  for (const std::string& b : backends) {
    skid::AppConfig c = base;
    long n = 0;
    if (b == "rti") {
      c.solver.backend = skid::SolverBackend::kRti;
      n = f.cycles;
    } else if (b == "rti-window") {
      c.solver.backend = skid::SolverBackend::kRti;
      n = f.ipopt_cycles;
    } else if (b == "ipopt") {
      c.solver.backend = skid::SolverBackend::kIpopt;
      n = f.ipopt_cycles;
    }
    if (n == 0) continue;
    c.sim.duration_s = (n - 1) / c.sim.control_rate_hz;
    if (!skid::validate(c, &error)) {
      skid::report(kTool, "the flags make the configuration invalid: %s", error.c_str());
      return skid::kExitUsage;
    }
    auto traj = long_trajectory(c, c.sim.duration_s, &error);
    if (!traj) {
      skid::report(kTool, "--trajectory %s", error.c_str());
      return skid::kExitDataErr;
    }
    std::fprintf(stderr, "skid-bench: %s, %ld cycles on %s (seed %ld) ...\n", b.c_str(), n,
                 traj->name().c_str(), f.seed);
    Run r;
    r.backend = b;
    r.res = skid::run_closed_loop(c, *traj, nullptr);
    if (!r.res.error.empty()) {
      skid::report(kTool, "%s: %s", b.c_str(), r.res.error.c_str());
      return skid::kExitSoftware;
    }
    if (csv) write_cdf(csv, b, r.res);
    runs->push_back(std::move(r));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // A direct reference keeps the rti backend linked whatever the order of the static archives.
  volatile auto keep_rti = &skid::make_rti_solver;
  (void)keep_rti;
  CLI::App app{"skid-bench: rti vs ipopt cycle time and tracking in the simulated closed loop"};
  skid::add_version_flag(app, kTool);
  Flags flags;
  add_flags(app, &flags);
  if (const int rc = skid::parse_flags(app, kTool, argc, argv); rc >= 0) return rc;

  std::vector<std::string> backends;
  if (const int rc = parse_backends(flags.backends, &backends)) return rc;
  skid::AppConfig base;
  if (const int rc = configure(flags, &base)) return rc;
  if (const int rc = skid::check_outputs(kTool, {{"--csv", flags.csv_path}})) return rc;
  if (const int rc = check_trajectory(base)) return rc;
  std::FILE* csv = nullptr;
  if (const int rc = open_csv(flags.csv_path, &csv)) return rc;

  add_rti_window(flags, &backends);
  std::vector<Run> runs;
  if (const int rc = run_backends(base, flags, backends, csv, &runs)) return rc;
  if (csv) std::fclose(csv);
  print_runs(runs);
  if (flags.digest) print_digest(runs);
  return 0;
}
