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

}  // namespace

int main(int argc, char** argv) {
  std::vector<HessianMode> modes = {HessianMode::kLimitedMemory, HessianMode::kExact,
                                    HessianMode::kGaussNewton};
  int cycles = 3000, compare_every = 50;
  double cycle_s = 0.001, start_s = 0.0, lag_s = 0.0, u_start = -1.0;
  EffortTerm effort = EffortTerm::kAbsolute;
  std::map<std::string, std::string> opts;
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
      modes = {m};
    } else if (a == "--cycles" && (v = next())) {
      cycles = std::atoi(v);
    } else if (a == "--cycle-s" && (v = next())) {
      cycle_s = std::atof(v);
    } else if (a == "--start-s" && (v = next())) {
      start_s = std::atof(v);
    } else if (a == "--compare-every" && (v = next())) {
      compare_every = std::atoi(v);
    } else if (a == "--plant-lag-s" && (v = next())) {
      lag_s = std::atof(v);
    } else if (a == "--u-start" && (v = next())) {
      u_start = std::atof(v);
    } else if (a == "--deviation") {
      effort = EffortTerm::kDeviation;
    } else if (a == "--opt" && (v = next())) {
      const char* eq = std::strchr(v, '=');
      if (!eq) return usage("--opt name=value");
      opts[std::string(v, eq)] = eq + 1;
    } else {
      return usage(("unknown or incomplete argument " + a).c_str());
    }
  }
  if (cycles < 1 || !(cycle_s > 0)) return usage("--cycles >= 1, --cycle-s > 0");

  std::string err;
  auto traj = make_trajectory("circle", &err);
  if (!traj) return usage(err.c_str());
  std::printf("%-15s %7s %8s %8s %8s %8s %6s %9s %9s %9s %9s %9s\n", "hessian", "cycles", "med_us",
              "p99_us", "max_us", "mean_it", "fallb", "du_med", "du_max", "pos_rms_m", "viol_med", "viol_max");
  for (HessianMode h : modes) {
    PlatformParams platform;
    OcpParams ocp;
    ocp.effort = effort;
    SolverParams sp;
    sp.backend = SolverBackend::kIpopt;
    sp.ipopt.hessian = h;
    sp.ipopt.options = opts;
    const auto made = Controller::make(platform, ocp, sp, *traj, &err);
    if (!made) return usage(err.c_str());
    Controller& c = *made;
    SolverParams ref_params;
    ref_params.backend = SolverBackend::kIpopt;
    ref_params.ipopt.hessian = HessianMode::kExact;
    ref_params.common.tol = 1e-9;
    auto ref = make_solver(c.model(), ocp, ref_params, &err);
    if (!ref) return usage(err.c_str());

    ControllerInput in;
    in.time_s = start_s;
    Pose x = traj->sample(start_s).pose;
    WheelSpeeds u = u_start >= 0 ? WheelSpeeds(u_start, u_start) : c.feed_forward(start_s);
    in.pose = x;
    in.wheel_speeds = u;
    c.initialise(in);
    std::vector<double> t_us, du_dev, viol;
    double it_sum = 0, sq = 0;
    int n_sq = 0;
    long fallbacks = 0;
    OcpInput oi;
    oi.ref.resize(ocp.horizon);
    for (int i = 1; i <= cycles; ++i) {
      in.time_s = start_s + i * cycle_s;
      in.pose = x;
      in.wheel_speeds = u;
      const ControllerOutput out = c.step(in);
      t_us.push_back(out.solve.solve_time_us);
      viol.push_back(out.solve.constraint_violation);
      it_sum += out.solve.iterations;
      fallbacks = out.fallbacks_total;
      if (compare_every > 0 && i % compare_every == 0) {
        // The same problem, solved to convergence from the controller's plan.
        for (int k = 0; k <= ocp.horizon; ++k) {
          const ReferenceSample s = traj->sample(in.time_s + k * ocp.stage_dt_s);
          oi.ref.pose[k] = s.pose;
          oi.ref.rate[k] = s.rate;
          oi.ref.u_ff[k] = c.feed_forward(in.time_s + k * ocp.stage_dt_s);
          oi.ref.u_lo[k] = c.wheel_floor().at(in.time_s + k * ocp.stage_dt_s);  // as the controller's
        }
        oi.x0 = x;
        oi.x0[2] = unwrap_near(x[2], oi.ref.pose[0][2]);
        oi.u0 = u.cwiseMax(oi.ref.u_lo[0]).cwiseMin(ocp.u_max);
        ref->reset(c.fallback_plan());
        const SolveSummary rs = ref->solve(oi, true);
        if (rs.usable())
          du_dev.push_back((ref->plan().u[1] - c.fallback_plan().u[1]).lpNorm<Eigen::Infinity>());
      }
      // Plant: wheel speeds follow the command within the acceleration bound.
      // Optional first-order lag (a hydraulic drive) before the rate limit.
      const WheelSpeeds target = lag_s > 0 ? WheelSpeeds(u + (out.command - u) * (cycle_s / (lag_s + cycle_s))) : out.command;
      const WheelSpeeds d = (target - u).cwiseMax(ocp.du_min * cycle_s).cwiseMin(ocp.du_max * cycle_s);
      u += d;
      x = c.model().step(Integrator::kRk4, x, u, cycle_s);
      if (i > cycles / 2) {
        const double e = (x.head<2>() - traj->sample(in.time_s + cycle_s).pose.head<2>()).norm();
        sq += e * e;
        ++n_sq;
      }
    }
    std::printf("%-15s %7d %8.0f %8.0f %8.0f %8.2f %6ld %9.2e %9.2e %9.4f %9.2e %9.2e\n",
                enum_name(h), cycles, pct(t_us, 0.5), pct(t_us, 0.99), pct(t_us, 1.0),
                it_sum / cycles, fallbacks, pct(du_dev, 0.5), pct(du_dev, 1.0),
                std::sqrt(sq / std::max(n_sq, 1)), pct(viol, 0.5), pct(viol, 1.0));
  }
  return 0;
}
