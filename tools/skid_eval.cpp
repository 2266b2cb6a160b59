// skid-eval: controller and simulated plant in simulated time, over one or more trajectories.
// Prints the paper's tracking table and the cycle-time distribution; optional JSON and CSV.
//
// Exit codes: 0 ok, 1 a run could not start, 64 bad flags, 66 missing / unreadable / invalid file.
#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app_config.hpp"
#include "skid/config.hpp"
#include "skid/feasibility.hpp"
#include "skid/names.hpp"
#include "skid/sim.hpp"
#include "skid_version.hpp"
#include "summary_json.hpp"

namespace {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

void print_table(const std::vector<skid::ClosedLoopResult>& results, const skid::SkidConfig& c) {
  std::printf("\nTracking (position against ground truth and against the estimated pose):\n");
  std::printf("%-18s %8s | %8s %8s %8s | %8s %8s | %8s %8s | %6s %5s\n", "trajectory", "cycles",
              "pos avg", "pos RMS", "pos max", "meas avg", "meas RMS", "vel avg", "vel RMS",
              "fallbk", "oob");
  std::printf("%-18s %8s | %8s %8s %8s | %8s %8s | %8s %8s | %6s %5s\n", "", "", "[cm]", "[cm]",
              "[cm]", "[cm]", "[cm]", "[mm/s]", "[mm/s]", "", "");
  for (const auto& r : results) {
    std::printf("%-18s %8ld | %8.2f %8.2f %8.2f | %8.2f %8.2f | %8.2f %8.2f | %6ld %5ld\n",
                r.name.c_str(), r.cycles, 100 * r.position_error_m.avg(),
                100 * r.position_error_m.rms(), 100 * r.position_error_m.max(),
                100 * r.position_error_measured_m.avg(), 100 * r.position_error_measured_m.rms(),
                1000 * r.velocity_error_mps.avg(), 1000 * r.velocity_error_mps.rms(), r.fallbacks,
                r.commands_out_of_bounds);
  }
  std::printf("paper (real platform): circle 5.42/5.45 cm, 1.4/1.8 mm/s; lemniscate 4.97/5.93 cm,"
              " 3.5/4.2 mm/s; repeated 5.00/6.20 cm, 3.8/5.0 mm/s (avg/RMS)\n");
  std::printf("\nEstimator at the end (slip given to the model; pose std from the covariance):\n");
  std::printf("%-18s %8s %8s %8s | %8s %8s | %8s %8s\n", "trajectory", "radius", "icr", "lateral",
              "std xy", "std hdg", "fixes", "rejected");
  std::printf("%-18s %8s %8s %8s | %8s %8s | %8s %8s\n", "", "[scale]", "[chi]", "[s/rad]", "[mm]",
              "[mrad]", "", "");
  for (const auto& r : results) {
    std::printf("%-18s %8.4f %8.3f %8.3f | %8.2f %8.2f | %8ld %8ld\n", r.name.c_str(),
                r.slip.radius_scale, r.slip.icr_expansion, r.slip.lateral_slip_gain,
                1000 * r.pose_std.head<2>().norm(), 1000 * r.pose_std[2], r.fixes_used,
                r.fixes_rejected);
  }
  std::printf("\nController cycle time (estimate + reference + warm start + solve), solver %s",
              skid::enum_name(c.solver.backend));
  if (c.solver.backend == skid::SolverBackend::kIpopt)
    std::printf(" (hessian %s)", skid::enum_name(c.solver.ipopt.hessian));
  std::printf(", max_iter %d, control rate %.0f Hz:\n", c.solver.common.max_iter,
              c.sim.control_rate_hz);
  std::printf("%-18s %9s %9s %9s %9s %10s %9s\n", "trajectory", "median", "p99", "p99.9", "max",
              "<1ms", "init");
  std::printf("%-18s %9s %9s %9s %9s %10s %9s\n", "", "[us]", "[us]", "[us]", "[us]", "[%]",
              "[us]");
  for (const auto& r : results) {
    const auto& h = r.cycle_time_us;
    std::printf("%-18s %9.0f %9.0f %9.0f %9.0f %10.2f %9.0f\n", r.name.c_str(), h.median(),
                h.percentile(0.99), h.percentile(0.999), h.max_us(), 100 * h.share_under(1000.0),
                r.init_solve_time_us);
  }
}

skid::Json to_json(const std::vector<skid::ClosedLoopResult>& results) {
  using skid::Json;
  auto stats = [](const skid::ErrorStats& e) { return Json{{"avg", e.avg()}, {"rms", e.rms()}, {"max", e.max()}}; };
  Json trajectories = Json::array();
  for (const auto& r : results) {
    const auto& h = r.cycle_time_us;
    Json t;
    t["name"] = r.name;
    t["cycles"] = r.cycles;
    t["position_error_m"] = stats(r.position_error_m);
    t["position_error_measured_m"] = stats(r.position_error_measured_m);
    t["heading_error_rad"] = stats(r.heading_error_rad);
    t["velocity_error_mps"] = Json{{"avg", r.velocity_error_mps.avg()}, {"rms", r.velocity_error_mps.rms()}};
    t["cycle_time_us"] = Json{{"median", h.median()}, {"p99", h.percentile(0.99)},
                              {"p999", h.percentile(0.999)}, {"max", h.max_us()}};
    t["share_under_1ms"] = h.share_under(1000.0);
    t["commands_out_of_bounds"] = r.commands_out_of_bounds;
    t["fallbacks"] = r.fallbacks;
    t["non_finite_commands"] = r.non_finite;
    t["max_command_rate_rad_s2"] = r.max_command_rate_rad_s2;
    t["init_solve_time_us"] = r.init_solve_time_us;
    t["init_iterations"] = r.init_iterations;
    t["estimator"] = Json{{"radius_scale", r.slip.radius_scale},
                          {"icr_expansion", r.slip.icr_expansion},
                          {"lateral_slip_gain", r.slip.lateral_slip_gain},
                          {"pose_std", {r.pose_std[0], r.pose_std[1], r.pose_std[2]}},
                          {"fixes_used", r.fixes_used}, {"fixes_rejected", r.fixes_rejected}};
    trajectories.push_back(t);
  }
  return Json{{"trajectories", trajectories}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-eval: NMPC against the simulated platform in simulated time"};
  skid::add_version_flag(app, "skid-eval");
  std::string trajectories = "circle,lemniscate,multi-lemniscate";
  std::string config_path, summary_json, log_csv, hessian, solver, effort;
  double duration_s = 0.0, control_rate_hz = 0.0;
  long seed = -1;
  int max_iter = -1;
  app.add_option("--trajectory", trajectories,
                 "circle|lemniscate|multi-lemniscate|FILE, comma-separated list");
  app.add_option("--config", config_path, "YAML overrides on top of the defaults");
  app.add_option("--duration-s", duration_s, "simulated seconds per trajectory (0: whole)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "plant random seed")->check(CLI::NonNegativeNumber);
  app.add_option("--max-iter", max_iter, "solver iterations per control cycle")
      ->check(CLI::Range(1, 1000));
  app.add_option("--hessian", hessian, "limited-memory|exact|gauss-newton (Ipopt)")
      ->check(CLI::IsMember(skid::enum_names<skid::HessianMode>()));
  app.add_option("--solver", solver, "ipopt|rti")
      ->check(CLI::IsMember(skid::enum_names<skid::SolverBackend>()));
  app.add_option("--effort", effort, "absolute (|u|_R, the paper) | deviation (|u - u_ff|_R)")
      ->check(CLI::IsMember(skid::enum_names<skid::EffortTerm>()));
  app.add_option("--control-rate-hz", control_rate_hz, "controller rate (default 1000)")
      ->check(CLI::Range(1.0, 10000.0));
  app.add_option("--summary-json", summary_json, "write the results as JSON");
  app.add_option("--log-csv", log_csv, "write every control cycle as CSV");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 64;
  }

  skid::AppConfig config;
  std::string error;
  if (!config_path.empty() && !skid::apply_config_file(config_path, &config, &error)) {
    std::fprintf(stderr, "skid-eval: %s\n", error.c_str());
    return 66;
  }
  if (seed >= 0) config.plant.seed = static_cast<uint64_t>(seed);
  if (max_iter > 0) config.solver.common.max_iter = max_iter;
  if (!hessian.empty())
    skid::parse_enum(hessian, &config.solver.ipopt.hessian);  // checked by IsMember
  if (!solver.empty())
    skid::parse_enum(solver, &config.solver.backend);
  if (!effort.empty())
    skid::parse_enum(effort, &config.ocp.effort);
  if (duration_s > 0.0) config.sim.duration_s = duration_s;
  if (control_rate_hz > 0.0) config.sim.control_rate_hz = control_rate_hz;
  if (!skid::validate(config, &error)) {
    std::fprintf(stderr, "skid-eval: %s\n", error.c_str());
    return 64;
  }

  const std::vector<std::string> names = split_list(trajectories);
  if (names.empty()) {
    std::fprintf(stderr, "skid-eval: --trajectory: empty list\n");
    return 64;
  }
  std::vector<std::unique_ptr<skid::Trajectory>> trajs;
  for (const auto& name : names) {
    skid::TrajectoryConfig tc = config.trajectory;
    tc.name = name;
    auto t = skid::make_trajectory(tc, &error);
    if (!t) {
      std::fprintf(stderr, "skid-eval: --trajectory %s: %s\n", name.c_str(), error.c_str());
      return 66;
    }
    // Where the reference leaves the wheel bounds, and by how much (before the run: its
    // tracking error there is the reference's, not the controller's).
    skid::FeasibilityReport feasibility;
    const bool go_on = skid::check_reference(*t, config.platform, config.ocp,
                                             config.trajectory.feasibility, &feasibility, &error);
    if (!feasibility.feasible()) {
      std::fprintf(stderr, "skid-eval: %s: reference outside the wheel bounds:\n%s",
                   t->name().c_str(), skid::feasibility_text(feasibility).c_str());
    }
    if (!go_on) {
      std::fprintf(stderr, "skid-eval: %s\n", error.c_str());
      return 65;  // EX_DATAERR: the trajectory is not drivable
    }
    trajs.push_back(std::move(t));
  }

  std::FILE* log = nullptr;
  if (!log_csv.empty()) {
    log = std::fopen(log_csv.c_str(), "w");
    if (!log) {
      std::fprintf(stderr, "skid-eval: --log-csv %s: %s\n", log_csv.c_str(), std::strerror(errno));
      return 66;
    }
    std::fputs(skid::closed_loop_csv_header(), log);
  }

  std::vector<skid::ClosedLoopResult> results;
  int rc = 0;
  for (const auto& t : trajs) {
    std::fprintf(stderr, "skid-eval: running %s (%.0f s simulated)...\n", t->name().c_str(),
                 config.sim.duration_s > 0 ? config.sim.duration_s : t->duration_s());
    results.push_back(skid::run_closed_loop(config, *t, log));
    if (!results.back().error.empty()) {
      std::fprintf(stderr, "skid-eval: %s: %s\n", t->name().c_str(), results.back().error.c_str());
      rc = 1;
    }
  }
  if (log) std::fclose(log);
  print_table(results, config);
  if (!summary_json.empty() && !skid::write_json_file(summary_json, to_json(results), &error)) {
    std::fprintf(stderr, "skid-eval: --summary-json %s\n", error.c_str());
    return 66;
  }
  return rc;
}
