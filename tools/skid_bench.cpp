// skid-bench: the rti and ipopt backends side by side on the same trajectory and plant seed, in
// the closed loop of skid-eval (controller + simulated plant, simulated time). Reports the cycle
// time (estimator + controller step, wall clock) median / p99 / p99.9 / max / share under 1 ms,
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

#include "app_config.hpp"
#include "closed_loop.hpp"
#include "skid/config.hpp"
#include "skid/rti.hpp"
#include "skid_version.hpp"
#include "tool_cli.hpp"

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
  std::printf("\nCycle time [us] (estimator + controller step, wall clock):\n");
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

}  // namespace

int main(int argc, char** argv) {
  // A direct reference keeps the rti backend linked whatever the order of the static archives.
  volatile auto keep_rti = &skid::make_rti_solver;
  (void)keep_rti;
  using skid::bounded;
  const char* tool = "skid-bench";
  CLI::App app{"skid-bench: rti vs ipopt cycle time and tracking in the simulated closed loop"};
  skid::add_version_flag(app, tool);
  long cycles = 1000000, ipopt_cycles = 20000;
  long seed = 1;
  std::string trajectory = "lemniscate", csv_path, backends = "rti,ipopt";
  std::vector<std::string> config_files;
  int max_iter = -1, qp_max_iter = -1;
  double qp_tol = -1.0;
  app.add_option("--cycles", cycles, "control cycles of the rti run")
      ->check(bounded(1, 1e9))
      ->capture_default_str();
  app.add_option("--ipopt-cycles", ipopt_cycles, "control cycles of the ipopt run (~1.2 ms each)")
      ->check(bounded(0, 1e9))
      ->capture_default_str();
  app.add_option("--trajectory", trajectory, "circle | lemniscate | multi-lemniscate | FILE")
      ->capture_default_str();
  app.add_option("--seed", seed, "plant random seed")
      ->check(bounded(0.0, 1e15))
      ->capture_default_str();
  app.add_option("--config", config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--csv", csv_path, "write the cycle-time CDF (backend,t_us,share_faster)");
  app.add_option("--backends", backends, "comma list of rti, ipopt (order = table order)")
      ->capture_default_str();
  app.add_option("--max-iter", max_iter, "SQP / Ipopt iterations per cycle (default solver.max_iter)")
      ->check(bounded(1, 1000));
  app.add_option("--qp-max-iter", qp_max_iter,
                 "rti: interior-point iterations per QP (default solver.rti.qp_max_iter)")
      ->check(bounded(1, 1000));
  app.add_option("--qp-tol", qp_tol, "rti: QP tolerance (default solver.rti.qp_tol)")
      ->check(bounded(1e-14, 0.1));
  bool digest = false;
  app.add_flag("--digest", digest,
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
  if (const int rc = skid::parse_flags(app, tool, argc, argv); rc >= 0) return rc;

  // Every entry checked before any run starts.
  std::vector<std::string> backend_list;
  for (size_t pos = 0; pos <= backends.size();) {
    const size_t comma = std::min(backends.find(',', pos), backends.size());
    const std::string b = backends.substr(pos, comma - pos);
    if (b != "rti" && b != "ipopt") {
      skid::report(tool, "--backends: each entry must be rti or ipopt, got '%s' in '%s'", b.c_str(),
                   backends.c_str());
      return skid::kExitUsage;
    }
    backend_list.push_back(b);
    pos = comma + 1;
  }

  skid::AppConfig base;
  std::string error;
  if (const int rc = skid::load_config_or_report(tool, config_files, "", &base)) return rc;
  base.trajectory.name = trajectory;
  base.plant.seed = static_cast<uint64_t>(seed);
  if (max_iter > 0) base.solver.common.max_iter = max_iter;
  if (qp_max_iter > 0) base.solver.rti.qp_max_iter = qp_max_iter;
  if (qp_tol > 0) base.solver.rti.qp_tol = qp_tol;
  if (const int rc = skid::check_outputs(tool, {{"--csv", csv_path}})) return rc;
  {  // the trajectory named before the long runs: a missing file is 66, not a failed run
    std::unique_ptr<skid::Trajectory> t;
    if (const int rc = skid::make_trajectory_arg(tool, base.trajectory, &t)) return rc;
  }

  std::vector<Run> runs;
  std::FILE* csv = nullptr;
  if (!csv_path.empty()) {
    csv = std::fopen(csv_path.c_str(), "w");
    if (!csv) {
      skid::report(tool, "--csv %s: cannot write", csv_path.c_str());
      return skid::kExitCantCreate;
    }
    std::fprintf(csv, "backend,t_us,share_faster\n");
  }
  // With both backends, rti also runs over the ipopt window (same trajectory, seed and cycles)
  // so that the tracking rows compare like with like.
  const auto listed = [&](const char* b) {
    return std::find(backend_list.begin(), backend_list.end(), b) != backend_list.end();
  };
  if (listed("rti") && listed("ipopt") && ipopt_cycles > 0 && ipopt_cycles < cycles)
    backend_list.push_back("rti-window");
  for (const std::string& b : backend_list) {
    skid::AppConfig c = base;
    long n = 0;
    if (b == "rti") {
      c.solver.backend = skid::SolverBackend::kRti;
      n = cycles;
    } else if (b == "rti-window") {
      c.solver.backend = skid::SolverBackend::kRti;
      n = ipopt_cycles;
    } else if (b == "ipopt") {
      c.solver.backend = skid::SolverBackend::kIpopt;
      n = ipopt_cycles;
    }
    if (n == 0) continue;
    c.sim.duration_s = (n - 1) / c.sim.control_rate_hz;
    if (!skid::validate(c, &error)) {
      skid::report(tool, "the flags make the configuration invalid: %s", error.c_str());
      return skid::kExitUsage;
    }
    auto traj = long_trajectory(c, c.sim.duration_s, &error);
    if (!traj) {
      skid::report(tool, "--trajectory %s", error.c_str());
      return skid::kExitDataErr;
    }
    std::fprintf(stderr, "skid-bench: %s, %ld cycles on %s (seed %ld) ...\n", b.c_str(), n,
                 traj->name().c_str(), seed);
    Run r;
    r.backend = b;
    r.res = skid::run_closed_loop(c, *traj, nullptr);
    if (!r.res.error.empty()) {
      skid::report(tool, "%s: %s", b.c_str(), r.res.error.c_str());
      return skid::kExitSoftware;
    }
    if (csv) {
      const std::string cdf = r.res.cycle_time_us.cdf_csv();
      size_t pos = cdf.find('\n');  // skip the header row
      pos = pos == std::string::npos ? 0 : pos + 1;
      while (pos < cdf.size()) {
        const size_t end = cdf.find('\n', pos);
        const std::string line = cdf.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
        if (!line.empty()) std::fprintf(csv, "%s,%s\n", b.c_str(), line.c_str());
        if (end == std::string::npos) break;
        pos = end + 1;
      }
    }
    runs.push_back(std::move(r));
  }
  if (csv) std::fclose(csv);
  print_runs(runs);
  if (digest) {
    std::printf("\nDigest (full precision):\n");
    for (const Run& r : runs) {
      const auto& s = r.res;
      std::printf("%-10s pos avg %.17g rms %.17g max %.17g  vel avg %.17g rms %.17g  du %.17g\n",
                  r.backend.c_str(), s.position_error_m.avg(), s.position_error_m.rms(),
                  s.position_error_m.max(), s.velocity_error_mps.avg(),
                  s.velocity_error_mps.rms(), s.max_command_rate_rad_s2);
    }
  }
  return 0;
}
