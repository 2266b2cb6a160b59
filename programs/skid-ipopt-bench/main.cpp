// skid-ipopt-bench: per-call cost and quality of the Ipopt real-time iteration.
// Closed loop at the control rate on the 12 m circle, plant = the controller's model with
// rate-limited wheel drives. Reports per-call solve time (median, p99, max) and, every
// --compare-every cycles, how far the real-time command u*_1 is from a converged solve of the
// same problem (exact Hessian, tol 1e-9).
//   skid-ipopt-bench [--hessian limited-memory|exact|gauss-newton|all] [--cycles N]
//                    [--cycle-s S] [--start-s S] [--compare-every K] [--opt name=value]...
//                    [--plant-lag-s S] [--u-start RAD_S] [--deviation]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "skid/controller.hpp"
#include "skid/names.hpp"

using namespace skid;

namespace {

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

int usage(const char* msg) {
  std::fprintf(stderr, "skid-ipopt-bench: %s\n", msg);
  return 64;
}

// A step's "the process goes on"; any other value is the exit code.
constexpr int kGoOn = -1;

struct BenchArgs {
  std::vector<HessianMode> modes = {HessianMode::kLimitedMemory, HessianMode::kExact,
                                    HessianMode::kGaussNewton};
  int cycles = 3000, compare_every = 50;
  double cycle_s = 0.001, start_s = 0.0, lag_s = 0.0, u_start = -1.0;
  EffortTerm effort = EffortTerm::kAbsolute;
  std::map<std::string, std::string> opts;
};

// One Hessian mode's figures over the run: a row of the table.
struct ModeStats {
  std::vector<double> t_us, du_dev, viol;
  double it_sum = 0, sq = 0;
  int n_sq = 0;
  long fallbacks = 0;
};

int parse_args(int argc, char** argv, BenchArgs* args) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--hessian" && (v = next())) {
      const std::string h = v;
      if (h == "all") continue;
      HessianMode m;
      if (!parse_enum(h, &m))
        return usage(("--hessian: " + enum_names_list<HessianMode>("|") + "|all").c_str());
      args->modes = {m};
    } else if (a == "--cycles" && (v = next())) {
      args->cycles = std::atoi(v);
    } else if (a == "--cycle-s" && (v = next())) {
      args->cycle_s = std::atof(v);
    } else if (a == "--start-s" && (v = next())) {
      args->start_s = std::atof(v);
    } else if (a == "--compare-every" && (v = next())) {
      args->compare_every = std::atoi(v);
    } else if (a == "--plant-lag-s" && (v = next())) {
      args->lag_s = std::atof(v);
    } else if (a == "--u-start" && (v = next())) {
      args->u_start = std::atof(v);
    } else if (a == "--deviation") {
      args->effort = EffortTerm::kDeviation;
    } else if (a == "--opt" && (v = next())) {
      const char* eq = std::strchr(v, '=');
      if (!eq) return usage("--opt name=value");
      args->opts[std::string(v, eq)] = eq + 1;
    } else {
      return usage(("unknown or incomplete argument " + a).c_str());
    }
  }
  if (args->cycles < 1 || !(args->cycle_s > 0)) return usage("--cycles >= 1, --cycle-s > 0");
  return kGoOn;
}

void print_header() {
  std::printf("%-15s %7s %8s %8s %8s %8s %6s %9s %9s %9s %9s %9s\n", "hessian", "cycles", "med_us",
              "p99_us", "max_us", "mean_it", "fallb", "du_med", "du_max", "pos_rms_m", "viol_med", "viol_max");
}

void print_row(HessianMode h, int cycles, const ModeStats& st) {
  std::printf("%-15s %7d %8.0f %8.0f %8.0f %8.2f %6ld %9.2e %9.2e %9.4f %9.2e %9.2e\n",
              enum_name(h), cycles, pct(st.t_us, 0.5), pct(st.t_us, 0.99), pct(st.t_us, 1.0),
              st.it_sum / cycles, st.fallbacks, pct(st.du_dev, 0.5), pct(st.du_dev, 1.0),
              std::sqrt(st.sq / std::max(st.n_sq, 1)), pct(st.viol, 0.5), pct(st.viol, 1.0));
}

// The controller's problem at time_s from its state (x, u), solved to convergence by `ref` from
// the controller's plan; the distance of the two u*_1 into *du_dev when that solve is usable.
// *oi is the caller's, kept from call to call.
void compare_with_converged(Controller& c, const OcpParams& ocp, const Trajectory& traj, double time_s,
                            const Pose& x, const WheelSpeeds& u, Solver* ref, OcpInput* oi,
                            std::vector<double>* du_dev) {
  for (int k = 0; k <= ocp.horizon; ++k) {
    const ReferenceSample s = traj.sample(time_s + k * ocp.stage_dt_s);
    oi->ref.pose[k] = s.pose;
    oi->ref.rate[k] = s.rate;
    oi->ref.u_ff[k] = c.feed_forward(time_s + k * ocp.stage_dt_s);
    oi->ref.u_lo[k] = c.wheel_floor().at(time_s + k * ocp.stage_dt_s);  // as the controller's
  }
  oi->x0 = x;
  oi->x0[2] = unwrap_near(x[2], oi->ref.pose[0][2]);
  oi->u0 = u.cwiseMax(oi->ref.u_lo[0]).cwiseMin(ocp.u_max);
  ref->reset(c.fallback_plan());
  const SolveSummary rs = ref->solve(*oi, true);
  if (rs.usable())
    du_dev->push_back((ref->plan().u[1] - c.fallback_plan().u[1]).lpNorm<Eigen::Infinity>());
}

// Plant: wheel speeds follow the command within the acceleration bound.
// Optional first-order lag (a hydraulic drive) before the rate limit.
void step_plant(const BenchArgs& a, const OcpParams& ocp, Controller& c, const WheelSpeeds& command,
                WheelSpeeds* u, Pose* x) {
  const double cycle_s = a.cycle_s, lag_s = a.lag_s;
  const WheelSpeeds target = lag_s > 0 ? WheelSpeeds(*u + (command - *u) * (cycle_s / (lag_s + cycle_s))) : command;
  const WheelSpeeds d = (target - *u).cwiseMax(ocp.du_min * cycle_s).cwiseMin(ocp.du_max * cycle_s);
  *u += d;
  *x = c.model().step(Integrator::kRk4, *x, *u, cycle_s);
}

// The closed loop of one mode: the controller against the plant, every --compare-every cycles
// against the converged solve, the position error over the second half.
ModeStats run_closed_loop(const BenchArgs& a, const OcpParams& ocp, const Trajectory& traj, Controller& c,
                          Solver* ref) {
  ControllerInput in;
  in.time_s = a.start_s;
  Pose x = traj.sample(a.start_s).pose;
  WheelSpeeds u = a.u_start >= 0 ? WheelSpeeds(a.u_start, a.u_start) : c.feed_forward(a.start_s);
  in.pose = x;
  in.wheel_speeds = u;
  c.initialise(in);
  ModeStats st;
  OcpInput oi;
  oi.ref.resize(ocp.horizon);
  for (int i = 1; i <= a.cycles; ++i) {
    in.time_s = a.start_s + i * a.cycle_s;
    in.pose = x;
    in.wheel_speeds = u;
    const ControllerOutput out = c.step(in);
    st.t_us.push_back(out.solve.solve_time_us);
    st.viol.push_back(out.solve.constraint_violation);
    st.it_sum += out.solve.iterations;
    st.fallbacks = out.fallbacks_total;
    if (a.compare_every > 0 && i % a.compare_every == 0)
      compare_with_converged(c, ocp, traj, in.time_s, x, u, ref, &oi, &st.du_dev);
    step_plant(a, ocp, c, out.command, &u, &x);
    if (i > a.cycles / 2) {
      const double e = (x.head<2>() - traj.sample(in.time_s + a.cycle_s).pose.head<2>()).norm();
      st.sq += e * e;
      ++st.n_sq;
    }
  }
  return st;
}

// One Hessian mode: the controller under test and the converged reference solver (exact Hessian,
// tol 1e-9), the closed loop, its row.
int run_mode(const BenchArgs& a, HessianMode h, const Trajectory& traj) {
  PlatformParams platform;
  OcpParams ocp;
  ocp.effort = a.effort;
  SolverParams sp;
  sp.backend = SolverBackend::kIpopt;
  sp.ipopt.hessian = h;
  sp.ipopt.options = a.opts;
  std::string err;
  const auto made = Controller::make(platform, ocp, sp, traj, &err);
  if (!made) return usage(err.c_str());
  Controller& c = *made;
  SolverParams ref_params;
  ref_params.backend = SolverBackend::kIpopt;
  ref_params.ipopt.hessian = HessianMode::kExact;
  ref_params.common.tol = 1e-9;
  auto ref = make_solver(c.model(), ocp, ref_params, &err);
  if (!ref) return usage(err.c_str());
  print_row(h, a.cycles, run_closed_loop(a, ocp, traj, c, ref.get()));
  return kGoOn;
}

}  // namespace

int main(int argc, char** argv) {
  BenchArgs args;
  if (const int rc = parse_args(argc, argv, &args); rc != kGoOn) return rc;
  std::string err;
  auto traj = make_trajectory("circle", &err);
  if (!traj) return usage(err.c_str());
  print_header();
  for (HessianMode h : args.modes)
    if (const int rc = run_mode(args, h, *traj); rc != kGoOn) return rc;
  return 0;
}
