// skid-eval: controller and simulated plant in simulated time, over one or more trajectories.
// Prints the paper's tracking table and the cycle-time distribution; optional JSON and CSV.
//
// Exit codes (tool_cli.hpp, listed by --help): 0 ok, 64 bad flags, 65 a trajectory file's data
// or a reference outside the wheel bounds, 66 a missing or unreadable file, 70 a run that could
// not start, 73 an output that cannot be written, 78 an invalid --config.
#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app_config/app_config.hpp"
#include "daemon_core/closed_loop.hpp"
#include "runtime/core_json.hpp"
#include "skid/config.hpp"
#include "skid/reference.hpp"
#include "skid/names.hpp"
#include "skid/plant.hpp"
#include "skid/text_file.hpp"
#include "skid_version.hpp"
#include "runtime/summary_json.hpp"
#include "runtime/tool_cli.hpp"

namespace {

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// --plants random:N[:seed] -> N and the seed (default 1); false on any other text.
bool parse_plants(const std::string& spec, int* count, uint64_t* seed) {
  const std::vector<std::string> f = [&] {
    std::vector<std::string> out;
    std::stringstream in(spec);
    for (std::string item; std::getline(in, item, ':');) out.push_back(item);
    return out;
  }();
  if (f.size() < 2 || f.size() > 3 || f[0] != "random") return false;
  try {
    std::size_t used = 0;
    const long n = std::stol(f[1], &used);
    if (used != f[1].size() || n < 1 || n > 10000) return false;
    *count = static_cast<int>(n);
    *seed = 1;
    if (f.size() == 3) {
      if (f[2].empty() || f[2][0] == '-') return false;
      *seed = std::stoull(f[2], &used);
      if (used != f[2].size()) return false;
    }
  } catch (const std::exception&) {
    return false;
  }
  return true;
}

// --set a.b.c=value -> the YAML overlay "a: {b: {c: value}}" (the value as YAML text).
bool set_to_yaml(const std::string& set, std::string* yaml) {
  const std::size_t eq = set.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  const std::vector<std::string> keys = [&] {
    std::vector<std::string> out;
    std::stringstream in(set.substr(0, eq));
    for (std::string k; std::getline(in, k, '.');) out.push_back(k);
    return out;
  }();
  std::string open, close;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i].empty()) return false;
    open += keys[i] + (i + 1 < keys.size() ? ": {" : ": ");
    if (i + 1 < keys.size()) close += "}";
  }
  *yaml = open + set.substr(eq + 1) + close + "\n";
  return true;
}

struct PlantRun {
  int plant = 0;
  skid::PlantParams params;
  skid::ClosedLoopResult result;
};

void print_plants(const std::vector<PlantRun>& runs, const skid::PlantParams& nominal,
                  const std::string& spec) {
  std::printf("\nRandom plants (%s, docs/plants.md): parameters\n", spec.c_str());
  std::printf("%5s %7s %7s %6s %6s %6s %6s %7s %6s %6s %6s\n", "plant", "r/r0", "c/c0", "chi",
              "lat", "long", "tau", "dz", "noise", "delay", "drop");
  std::printf("%5s %7s %7s %6s %6s %6s %6s %7s %6s %6s %6s\n", "", "", "", "", "", "", "[s]",
              "[rad/s]", "[cm]", "[ms]", "[%]");
  int last = -1;
  for (const PlantRun& r : runs) {
    if (r.plant == last) continue;
    last = r.plant;
    const skid::PlantParams& p = r.params;
    std::printf("%5d %7.4f %7.4f %6.3f %6.3f %6.3f %6.3f %7.4f %6.2f %6.0f %6.1f\n", r.plant,
                p.wheel_radius_m / nominal.wheel_radius_m, p.half_track_m / nominal.half_track_m,
                p.icr_expansion, p.lateral_slip_gain, p.longitudinal_slip,
                p.drive_time_constant_s, p.drive_dead_zone_rad_s, 100 * p.vslam_position_noise_m,
                1000 * p.vslam_latency_s, 100 * p.vslam_dropout_probability);
  }
  std::printf("\nRandom plants: tracking (position against ground truth; along-track > 0 ahead)\n");
  // Whole run, then after the start transient (trajectory time >= kSettleS: the platform
  // joining the reference from rest).
  // "ff out": share of the cycles whose reference window, through the model with the
  // estimated slip, leaves the wheel bounds (undrivable for this plant: docs/plants.md).
  std::printf("%5s %-18s | %8s %8s %8s | %8s | %8s | %8s %8s %8s | %6s %6s %5s\n", "plant",
              "trajectory", "pos avg", "pos RMS", "pos max", "along", "vel RMS", "RMS>10s",
              "along>10", "vel>10s", "ff out", "fallbk", "oob");
  std::printf("%5s %-18s | %8s %8s %8s | %8s | %8s | %8s %8s %8s | %6s %6s %5s\n", "", "", "[cm]",
              "[cm]", "[cm]", "[cm]", "[mm/s]", "[cm]", "[cm]", "[mm/s]", "[%]", "", "");
  const PlantRun* worst_rms = nullptr;
  const PlantRun* worst_along = nullptr;
  const PlantRun* worst_vel = nullptr;
  long fallbacks = 0, oob = 0;
  for (const PlantRun& r : runs) {
    const skid::ClosedLoopResult& c = r.result;
    std::printf("%5d %-18s | %8.2f %8.2f %8.2f | %8.2f | %8.2f | %8.2f %8.2f %8.2f | %6.1f %6ld %5ld\n",
                r.plant, c.name.c_str(), 100 * c.position_error_m.avg(),
                100 * c.position_error_m.rms(), 100 * c.position_error_m.max(),
                100 * c.mean_along_track_error_m(), 1000 * c.velocity_error_mps.rms(),
                100 * c.position_error_settled_m.rms(), 100 * c.mean_along_track_error_settled_m(),
                1000 * c.velocity_error_settled_mps.rms(),
                c.cycles ? 100.0 * c.ff_outside_cycles / c.cycles : 0.0, c.fallbacks,
                c.commands_out_of_bounds);
    if (!worst_rms || c.position_error_m.rms() > worst_rms->result.position_error_m.rms())
      worst_rms = &r;
    if (!worst_along || std::abs(c.mean_along_track_error_m()) >
                            std::abs(worst_along->result.mean_along_track_error_m()))
      worst_along = &r;
    if (!worst_vel || c.velocity_error_mps.rms() > worst_vel->result.velocity_error_mps.rms())
      worst_vel = &r;
    fallbacks += c.fallbacks;
    oob += c.commands_out_of_bounds;
  }
  if (!worst_rms) return;
  std::printf("summary: %zu runs; worst pos RMS %.2f cm (plant %d, %s); worst |along| %.2f cm "
              "(plant %d, %s); worst vel RMS %.2f mm/s (plant %d, %s); fallbacks %ld, "
              "out of bounds %ld\n",
              runs.size(), 100 * worst_rms->result.position_error_m.rms(), worst_rms->plant,
              worst_rms->result.name.c_str(),
              100 * std::abs(worst_along->result.mean_along_track_error_m()), worst_along->plant,
              worst_along->result.name.c_str(), 1000 * worst_vel->result.velocity_error_mps.rms(),
              worst_vel->plant, worst_vel->result.name.c_str(), fallbacks, oob);
  // The same worst cases after the start transient.
  auto worst = [&](auto value) {
    const PlantRun* w = &runs.front();
    for (const PlantRun& r : runs)
      if (value(r.result) > value(w->result)) w = &r;
    return w;
  };
  const PlantRun* ws = worst([](const skid::ClosedLoopResult& c) { return c.position_error_settled_m.rms(); });
  const PlantRun* wa =
      worst([](const skid::ClosedLoopResult& c) { return std::abs(c.mean_along_track_error_settled_m()); });
  const PlantRun* wv = worst([](const skid::ClosedLoopResult& c) { return c.velocity_error_settled_mps.rms(); });
  std::printf("after %.0f s: worst pos RMS %.2f cm (plant %d, %s); worst |along| %.2f cm (plant %d, %s); "
              "worst vel RMS %.2f mm/s (plant %d, %s)\n",
              skid::ClosedLoopResult::kSettleS, 100 * ws->result.position_error_settled_m.rms(),
              ws->plant, ws->result.name.c_str(),
              100 * std::abs(wa->result.mean_along_track_error_settled_m()), wa->plant,
              wa->result.name.c_str(), 1000 * wv->result.velocity_error_settled_mps.rms(), wv->plant,
              wv->result.name.c_str());
}

// The daemon's record of each run: its mode changes with their reasons, the start gate's holds,
// the state it ended in (a run the core did not finish says so here first).
void print_modes(const std::vector<skid::ClosedLoopResult>& results) {
  for (const auto& r : results) {
    std::printf("%s: %s", r.name.c_str(), r.mode_changes.empty() ? "no mode change" : "modes");
    for (const skid::ModeChange& m : r.mode_changes)
      std::printf(" -> %s (%s, %.2f s)", skid::to_string(m.to), m.reason, m.time_s);
    if (r.mode_changes_dropped > 0) std::printf(" (+%ld not kept)", r.mode_changes_dropped);
    std::printf("; ended %s", skid::to_string(r.final_state));
    if (r.gate.blocked_cycles > 0)
      std::printf("; start gate held %.2f s (%s)", r.gate.held_s, r.gate.last_reason.c_str());
    std::printf("\n");
  }
}

void print_table(const std::vector<skid::ClosedLoopResult>& results, const skid::SkidConfig& c) {
  std::printf("\nTracking (position against ground truth and against the estimated pose):\n");
  std::printf("%-18s %8s | %8s %8s %8s | %8s %8s | %8s %8s | %8s %8s | %6s %5s\n", "trajectory",
              "cycles", "pos avg", "pos RMS", "pos max", "meas avg", "meas RMS", "vel avg",
              "vel RMS", "RMS>10s", "vel>10s", "fallbk", "oob");
  std::printf("%-18s %8s | %8s %8s %8s | %8s %8s | %8s %8s | %8s %8s | %6s %5s\n", "", "", "[cm]",
              "[cm]", "[cm]", "[cm]", "[cm]", "[mm/s]", "[mm/s]", "[cm]", "[mm/s]", "", "");
  for (const auto& r : results) {
    std::printf("%-18s %8ld | %8.2f %8.2f %8.2f | %8.2f %8.2f | %8.2f %8.2f | %8.2f %8.2f | %6ld %5ld\n",
                r.name.c_str(), r.cycles, 100 * r.position_error_m.avg(),
                100 * r.position_error_m.rms(), 100 * r.position_error_m.max(),
                100 * r.position_error_measured_m.avg(), 100 * r.position_error_measured_m.rms(),
                1000 * r.velocity_error_mps.avg(), 1000 * r.velocity_error_mps.rms(),
                100 * r.position_error_settled_m.rms(), 1000 * r.velocity_error_settled_mps.rms(),
                r.fallbacks, r.commands_out_of_bounds);
  }
  for (const auto& r : results) {
    if (r.ff_outside_cycles == 0) continue;
    std::printf("%s: the reference leaves the wheel bounds through the model with the estimated "
                "slip in %.1f %% of the cycles, by up to %.3f rad/s (undrivable there)\n",
                r.name.c_str(), r.cycles ? 100.0 * r.ff_outside_cycles / r.cycles : 0.0,
                r.ff_excess_max_rad_s);
  }
  print_modes(results);
  std::printf("paper (real platform): circle 5.42/5.45 cm, 1.4/1.8 mm/s; lemniscate 4.97/5.93 cm,"
              " 3.5/4.2 mm/s; repeated 5.00/6.20 cm, 3.8/5.0 mm/s (avg/RMS)\n");
  std::printf("\nEstimator at the end (slip given to the model; pose std from the covariance;"
              " the fix noise in use):\n");
  std::printf("%-18s %8s %8s %8s | %8s %8s | %8s %8s | %8s %8s | %8s %6s | %8s %8s\n",
              "trajectory", "radius", "icr", "lateral", "std xy", "std hdg", "fix xy", "fix hdg",
              "fixes", "rejected", "gated", "resets", "bias xy", "bias hdg");
  std::printf("%-18s %8s %8s %8s | %8s %8s | %8s %8s | %8s %8s | %8s %6s | %8s %8s\n", "",
              "[scale]", "[chi]", "[s/rad]", "[mm]", "[mrad]", "[mm]", "[mrad]", "", "",
              "[s]", "", "[mm]", "[mrad]");
  for (const auto& r : results) {
    std::printf("%-18s %8.4f %8.3f %8.3f | %8.2f %8.2f | %8.2f %8.2f | %8ld %8ld | %8.2f %6ld |"
                " %8.2f %8.2f\n",
                r.name.c_str(), r.slip.radius_scale, r.slip.icr_expansion,
                r.slip.lateral_slip_gain, 1000 * r.pose_std.head<2>().norm(), 1000 * r.pose_std[2],
                1000 * r.fix_noise_std[0], 1000 * r.fix_noise_std[1], r.fixes_used,
                r.fixes_rejected, r.longest_gated_run_s, r.gate_resets,
                1000 * r.fix_bias.head<2>().norm(), 1000 * r.fix_bias[2]);
  }
  std::printf("(gated: the longest time a run of gated fixes kept the filter on odometry alone)\n");
  std::printf("\nCycle time (the daemon's cycle: samples, estimator, modes, controller step, shaping), solver %s",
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
    // After the start transient (trajectory time >= 10 s).
    t["settled"] = Json{{"position_error_m", stats(r.position_error_settled_m)},
                        {"velocity_error_mps", Json{{"avg", r.velocity_error_settled_mps.avg()},
                                                    {"rms", r.velocity_error_settled_mps.rms()}}},
                        {"mean_along_track_error_m", r.mean_along_track_error_settled_m()}};
    t["cycle_time_us"] = Json{{"median", h.median()}, {"p99", h.percentile(0.99)},
                              {"p999", h.percentile(0.999)}, {"max", h.max_us()}};
    t["share_under_1ms"] = h.share_under(1000.0);
    t["commands_out_of_bounds"] = r.commands_out_of_bounds;
    t["fallbacks"] = r.fallbacks;
    t["non_finite_commands"] = r.non_finite;
    t["max_command_rate_rad_s2"] = r.max_command_rate_rad_s2;
    t["max_stream_rate_rad_s2"] = r.max_stream_rate_rad_s2;
    t["init_solve_time_us"] = r.init_solve_time_us;
    t["init_iterations"] = r.init_iterations;
    t["mean_along_track_error_m"] = r.mean_along_track_error_m();
    t["reference_outside_bounds"] = Json{{"cycles", r.ff_outside_cycles},
                                         {"max_excess_rad_s", r.ff_excess_max_rad_s}};
    t["estimator"] = Json{{"radius_scale", r.slip.radius_scale},
                          {"icr_expansion", r.slip.icr_expansion},
                          {"lateral_slip_gain", r.slip.lateral_slip_gain},
                          {"pose_std", {r.pose_std[0], r.pose_std[1], r.pose_std[2]}},
                          {"fix_noise_std", {r.fix_noise_std[0], r.fix_noise_std[1]}},
                          {"fixes_used", r.fixes_used}, {"fixes_rejected", r.fixes_rejected},
                          {"longest_gated_run", r.longest_gated_run},
                          {"longest_gated_run_s", r.longest_gated_run_s},
                          {"gate_resets", r.gate_resets},
                          {"fix_bias", {r.fix_bias[0], r.fix_bias[1], r.fix_bias[2]}}};
    // The core's record as skid-nmpcd's summary has it (docs/daemon.md, "Summary").
    t["run_cycles"] = r.run_cycles;
    t["final_state"] = skid::to_string(r.final_state);
    t["gate"] = skid::to_json(r.gate);
    t["mode_changes_dropped"] = r.mode_changes_dropped;
    t["mode_changes"] = skid::json_mode_changes(r.mode_changes);
    trajectories.push_back(t);
  }
  return Json{{"trajectories", trajectories}};
}

constexpr const char* kTool = "skid-eval";

// The command line; a value left at its default (empty, 0 or -1) keeps the configuration's.
struct Flags {
  std::string trajectories = "circle,lemniscate,multi-lemniscate";
  std::vector<std::string> config_files;
  std::string summary_json, log_csv, hessian, solver, effort, plants;
  std::vector<std::string> sets;
  double duration_s = 0.0, control_rate_hz = 0.0;
  long seed = -1;
  int max_iter = -1;
};

void add_flags(CLI::App& app, Flags* f) {
  using skid::bounded;
  app.add_option("--trajectory", f->trajectories,
                 "circle|lemniscate|multi-lemniscate|FILE, comma-separated list")
      ->capture_default_str();
  app.add_option("--config", f->config_files,
                 "YAML config file (repeatable: applied in order over the built-in defaults)");
  app.add_option("--duration-s", f->duration_s, "simulated seconds per trajectory (0: whole)")
      ->check(bounded(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--seed", f->seed, "plant random seed (default plant.seed)")
      ->check(bounded(0.0, 1e15));
  app.add_option("--max-iter", f->max_iter, "solver iterations per control cycle (default solver.max_iter)")
      ->check(bounded(1, 1000));
  app.add_option("--hessian", f->hessian, "limited-memory|exact|gauss-newton (Ipopt; default solver.ipopt.hessian)")
      ->check(CLI::IsMember(skid::enum_names<skid::HessianMode>()));
  app.add_option("--solver", f->solver, "ipopt|rti (default solver.backend)")
      ->check(CLI::IsMember(skid::enum_names<skid::SolverBackend>()));
  app.add_option("--effort", f->effort,
                 "absolute (|u|_R, the paper) | deviation (|u - u_ff|_R) (default ocp.effort)")
      ->check(CLI::IsMember(skid::enum_names<skid::EffortTerm>()));
  app.add_option("--control-rate-hz", f->control_rate_hz, "controller rate (default sim.control_rate_hz)")
      ->check(bounded(1.0, 10000.0));
  app.add_option("--plants", f->plants,
                 "random:N[:seed]: every trajectory on N plants drawn from docs/plants.md's "
                 "distribution (N 1..10000, seed default 1); prints the per-plant table and a summary");
  app.add_option("--set", f->sets,
                 "KEY=VALUE config override after --config, e.g. --set estimator.gate_chi2=20 "
                 "(repeatable)");
  app.add_option("--summary-json", f->summary_json, "write the results as JSON");
  app.add_option("--log-csv", f->log_csv, "write every control cycle as CSV");
  app.footer(skid::help_footer(
      {{0, "every run finished"},
       {skid::kExitUsage, "usage: unknown flag, missing value, number not finite or out of range, "
                          "flags that make the configuration invalid"},
       {skid::kExitDataErr, "a trajectory file's data is bad, or a reference leaves the wheel bounds "
                            "(trajectory.feasibility: reject)"},
       {skid::kExitNoInput, "a --config or trajectory file is missing, a directory or unreadable"},
       {skid::kExitSoftware, "a run could not start (its message says why)"},
       {skid::kExitCantCreate, "--summary-json or --log-csv cannot be written"},
       {skid::kExitConfig, "invalid --config (the message names the key)"}},
      "no file is read without --config: the built-in defaults (config/skid-nmpcd.yaml lists them "
      "with their comments); each --config is applied in order over them"));
}

// --plants: how many plants to draw, and the draw's seed (no plants: count 0).
struct PlantDraw {
  int count = 0;
  uint64_t seed = 1;
};

// Each --set in order over the loaded config; 0, or 64 naming the first bad one.
int apply_sets(const std::vector<std::string>& sets, skid::AppConfig* config) {
  std::string error;
  for (const std::string& set : sets) {
    std::string yaml;
    if (!set_to_yaml(set, &yaml)) {
      std::fprintf(stderr, "skid-eval: --set %s: must be KEY=VALUE (KEY dotted, e.g. ocp.horizon)\n",
                   set.c_str());
      return skid::kExitUsage;
    }
    if (!skid::apply_config_yaml(yaml, config, &error)) {
      std::fprintf(stderr, "skid-eval: --set %s: %s\n", set.c_str(), error.c_str());
      return skid::kExitUsage;
    }
  }
  return 0;
}

// The run's configuration: the --config files, then each --set, then the flags, checked as a
// whole; 0 or the exit code.
int configure(const Flags& f, skid::AppConfig* config, PlantDraw* draw) {
  if (const int rc = skid::load_config_or_report(kTool, f.config_files, "", config)) return rc;
  if (const int rc = apply_sets(f.sets, config)) return rc;
  if (!f.plants.empty() && !parse_plants(f.plants, &draw->count, &draw->seed)) {
    std::fprintf(stderr, "skid-eval: --plants %s: must be random:N[:seed], N in 1..10000\n",
                 f.plants.c_str());
    return skid::kExitUsage;
  }
  if (f.seed >= 0) config->plant.seed = static_cast<uint64_t>(f.seed);
  if (f.max_iter > 0) config->solver.common.max_iter = f.max_iter;
  if (!f.hessian.empty())
    skid::parse_enum(f.hessian, &config->solver.ipopt.hessian);  // checked by IsMember
  if (!f.solver.empty())
    skid::parse_enum(f.solver, &config->solver.backend);
  if (!f.effort.empty())
    skid::parse_enum(f.effort, &config->ocp.effort);
  if (f.duration_s > 0.0) config->sim.duration_s = f.duration_s;
  if (f.control_rate_hz > 0.0) config->sim.control_rate_hz = f.control_rate_hz;
  std::string error;
  if (!skid::validate(*config, &error)) {
    skid::report(kTool, "the flags make the configuration invalid: %s", error.c_str());
    return skid::kExitUsage;
  }
  return 0;
}

// --trajectory as its list of names; 64 when it names none.
int trajectory_names(const Flags& f, std::vector<std::string>* names) {
  *names = split_list(f.trajectories);
  if (names->empty()) {
    skid::report(kTool, "--trajectory: must name at least one trajectory, got '%s'", f.trajectories.c_str());
    return skid::kExitUsage;
  }
  return 0;
}

using Trajectories = std::vector<std::unique_ptr<skid::Trajectory>>;

// Every named trajectory made and checked against the wheel bounds before the first run starts;
// 0 or the exit code.
int prepare_trajectories(const std::vector<std::string>& names, const skid::AppConfig& config,
                         Trajectories* trajs) {
  std::string error;
  for (const auto& name : names) {
    skid::TrajectoryConfig tc = config.trajectory;
    tc.name = name;
    std::unique_ptr<skid::Trajectory> t;
    if (const int rc = skid::make_trajectory_arg(kTool, tc, &t)) return rc;
    // Where the reference leaves the wheel bounds, and by how much (before the run: its
    // tracking error there is the reference's, not the controller's).
    // Under trajectory.feasibility: rescale, t becomes the slower schedule: where and by how
    // much it was slowed, then what slowing could not fix.
    skid::ReferencePrep prep;
    const bool go_on =
        skid::prepare_reference(&t, config.platform, config.ocp, config.trajectory, &prep, &error);
    const std::string prep_text = skid::reference_prep_text(prep, "  ");
    if (!prep_text.empty())
      std::fprintf(stderr, "skid-eval: %s (%.1f s):\n%s",
                   skid::printable_text(t->name()).c_str(), t->duration_s(), prep_text.c_str());
    if (!go_on) {
      skid::report(kTool, "%s", error.c_str());
      return skid::kExitDataErr;  // the trajectory is not drivable
    }
    trajs->push_back(std::move(t));
  }
  return 0;
}

// --log-csv opened with its header (no flag: *log stays null); 0, or 73.
int open_log(const std::string& path, std::FILE** log) {
  if (path.empty()) return 0;
  *log = std::fopen(path.c_str(), "w");
  if (!*log) {
    skid::report(kTool, "--log-csv %s: cannot write: %s", path.c_str(), std::strerror(errno));
    return skid::kExitCantCreate;
  }
  std::fputs(skid::closed_loop_csv_header(), *log);
  return 0;
}

// What the runs gave: the summary's rows, with --plants the plant of each, and the exit code
// they choose (70 when a run failed; the other runs still go on and are reported).
struct Evaluation {
  std::vector<skid::ClosedLoopResult> results;
  std::vector<PlantRun> plant_runs;
  int rc = 0;
};

// Every trajectory on the configured plant, in order.
void run_nominal(const skid::AppConfig& config, const Trajectories& trajs, std::FILE* log,
                 Evaluation* e) {
  for (const auto& t : trajs) {
    skid::report(kTool, "running %s (%.0f s simulated)...", t->name().c_str(),
                 config.sim.duration_s > 0 ? config.sim.duration_s : t->duration_s());
    e->results.push_back(skid::run_closed_loop(config, *t, log));
    if (!e->results.back().error.empty()) {
      skid::report(kTool, "%s: %s", t->name().c_str(), e->results.back().error.c_str());
      e->rc = skid::kExitSoftware;
    }
  }
}

// Every trajectory on each drawn plant; 64 when a drawn plant makes the configuration invalid
// (the runs stop there), else 0.
int run_plants(const skid::AppConfig& config, const PlantDraw& draw, const Trajectories& trajs,
               std::FILE* log, Evaluation* e) {
  std::string error;
  for (int k = 0; k < draw.count; ++k) {
    skid::AppConfig c = config;
    c.plant = skid::random_plant(config.plant, draw.seed, k);
    if (!skid::validate(c, &error)) {
      std::fprintf(stderr, "skid-eval: --plants: plant %d: %s\n", k, error.c_str());
      return skid::kExitUsage;
    }
    for (const auto& t : trajs) {
      std::fprintf(stderr, "skid-eval: plant %d, %s...\n", k, t->name().c_str());
      e->plant_runs.push_back({k, c.plant, skid::run_closed_loop(c, *t, log)});
      const skid::ClosedLoopResult& result = e->plant_runs.back().result;
      if (!result.error.empty()) {
        std::fprintf(stderr, "skid-eval: plant %d, %s: %s\n", k, t->name().c_str(), result.error.c_str());
        e->rc = skid::kExitSoftware;
      }
      e->results.push_back(result);
      e->results.back().name = "plant" + std::to_string(k) + ":" + e->results.back().name;
    }
  }
  return 0;
}

// --summary-json written (no flag: nothing); 0, or 73.
int write_summary(const std::string& path, const std::vector<skid::ClosedLoopResult>& results) {
  std::string error;
  if (!path.empty() && !skid::write_json_file(path, to_json(results), &error)) {
    skid::report(kTool, "--summary-json %s", error.c_str());
    return skid::kExitCantCreate;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"skid-eval: NMPC against the simulated platform in simulated time"};
  skid::add_version_flag(app, kTool);
  Flags flags;
  add_flags(app, &flags);
  if (const int rc = skid::parse_flags(app, kTool, argc, argv); rc >= 0) return rc;

  skid::AppConfig config;
  PlantDraw draw;
  if (const int rc = configure(flags, &config, &draw)) return rc;
  std::vector<std::string> names;
  if (const int rc = trajectory_names(flags, &names)) return rc;
  if (const int rc = skid::check_outputs(kTool, {{"--summary-json", flags.summary_json},
                                                 {"--log-csv", flags.log_csv}}))
    return rc;
  Trajectories trajectories;
  if (const int rc = prepare_trajectories(names, config, &trajectories)) return rc;
  std::FILE* log = nullptr;
  if (const int rc = open_log(flags.log_csv, &log)) return rc;

  Evaluation evaluation;
  if (draw.count > 0) {
    if (const int rc = run_plants(config, draw, trajectories, log, &evaluation)) return rc;
  } else {
    run_nominal(config, trajectories, log, &evaluation);
  }
  if (log) std::fclose(log);
  if (draw.count > 0)
    print_plants(evaluation.plant_runs, config.plant, flags.plants);
  else
    print_table(evaluation.results, config);
  if (const int rc = write_summary(flags.summary_json, evaluation.results)) return rc;
  return evaluation.rc;
}
