// skid-bench: the rti and ipopt backends side by side on the same trajectory and plant seed, in
// the closed loop of skid-eval (controller + simulated plant, simulated time). Reports the cycle
// time (estimator + controller step, wall clock) median / p99 / p99.9 / max / share under 1 ms,
// the ratio of the medians and the tracking table; optionally the cycle-time CDF as CSV.
// Not a test: absolute times depend on the machine and its load; compare within one run.
//
// Exit codes: 0 ok, 1 a run failed, 64 bad flags, 66 unreadable config.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app_config.hpp"
#include "skid/config.hpp"
#include "skid/rti.hpp"
#include "skid/sim.hpp"
#include "skid_version.hpp"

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
  CLI::App app{"skid-bench: rti vs ipopt cycle time and tracking in the simulated closed loop"};
  skid::add_version_flag(app, "skid-bench");
  long cycles = 1000000, ipopt_cycles = 20000;
  long seed = 1;
  std::string trajectory = "lemniscate", config_path, csv_path, backends = "rti,ipopt";
  int max_iter = -1, qp_max_iter = -1;
  double qp_tol = -1.0;
  app.add_option("--cycles", cycles, "control cycles of the rti run")->check(CLI::PositiveNumber);
  app.add_option("--ipopt-cycles", ipopt_cycles, "control cycles of the ipopt run (~1.2 ms each)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--trajectory", trajectory, "circle | lemniscate | multi-lemniscate");
  app.add_option("--seed", seed, "plant random seed")->check(CLI::NonNegativeNumber);
  app.add_option("--config", config_path, "YAML overrides on top of the defaults");
  app.add_option("--csv", csv_path, "write the cycle-time CDF (backend,t_us,share_faster)");
  app.add_option("--backends", backends, "comma list of rti, ipopt (order = table order)");
  app.add_option("--max-iter", max_iter, "SQP / Ipopt iterations per cycle");
  app.add_option("--qp-max-iter", qp_max_iter, "rti: interior-point iterations per QP");
  app.add_option("--qp-tol", qp_tol, "rti: QP tolerance");
  bool digest = false;
  app.add_flag("--digest", digest,
               "print the tracking sums to 17 digits (to check a speed-up changes no result)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 64;
  }

  skid::AppConfig base;
  std::string error;
  if (!config_path.empty() && !skid::apply_config_file(config_path, &base, &error)) {
    std::fprintf(stderr, "skid-bench: --config %s\n", error.c_str());
    return 66;
  }
  base.trajectory.name = trajectory;
  base.plant.seed = static_cast<uint64_t>(seed);
  if (max_iter > 0) base.solver.common.max_iter = max_iter;
  if (qp_max_iter > 0) base.solver.rti.qp_max_iter = qp_max_iter;
  if (qp_tol > 0) base.solver.rti.qp_tol = qp_tol;

  std::vector<Run> runs;
  std::FILE* csv = nullptr;
  if (!csv_path.empty()) {
    csv = std::fopen(csv_path.c_str(), "w");
    if (!csv) {
      std::fprintf(stderr, "skid-bench: --csv %s: cannot open\n", csv_path.c_str());
      return 66;
    }
    std::fprintf(csv, "backend,t_us,share_faster\n");
  }
  // With both backends, rti also runs over the ipopt window (same trajectory, seed and cycles)
  // so that the tracking rows compare like with like.
  std::string rest = backends;
  if (backends.find("rti") != std::string::npos && backends.find("ipopt") != std::string::npos &&
      ipopt_cycles > 0 && ipopt_cycles < cycles)
    rest += ",rti-window";
  while (!rest.empty()) {
    const size_t comma = rest.find(',');
    const std::string b = rest.substr(0, comma);
    rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
    if (b.empty()) continue;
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
    } else {
      std::fprintf(stderr, "skid-bench: --backends: unknown backend '%s'\n", b.c_str());
      return 64;
    }
    if (n == 0) continue;
    c.sim.duration_s = (n - 1) / c.sim.control_rate_hz;
    if (!skid::validate(c, &error)) {
      std::fprintf(stderr, "skid-bench: %s\n", error.c_str());
      return 64;
    }
    auto traj = long_trajectory(c, c.sim.duration_s, &error);
    if (!traj) {
      std::fprintf(stderr, "skid-bench: --trajectory %s\n", error.c_str());
      return 66;
    }
    std::fprintf(stderr, "skid-bench: %s, %ld cycles on %s (seed %ld) ...\n", b.c_str(), n,
                 traj->name().c_str(), seed);
    Run r;
    r.backend = b;
    r.res = skid::run_closed_loop(c, *traj, nullptr);
    if (!r.res.error.empty()) {
      std::fprintf(stderr, "skid-bench: %s: %s\n", b.c_str(), r.res.error.c_str());
      return 1;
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
