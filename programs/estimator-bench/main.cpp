// estimator-bench: wall-clock cost of the estimator per control cycle (docs/estimation.md) on the
// simulated plant: the 1 kHz wheel sample (EKF prediction of mean and 6x6 covariance), a VSLAM
// fix (gate, update and the replay over the latency) and the estimate, median / p99 / max, with
// the slip adaptation on and off. Usage: estimator-bench [seconds simulated, default 60]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "skid/estimator.hpp"
#include "skid/plant.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Stats {
  std::vector<double> ns;
  void print(const char* what) {
    if (ns.empty()) return;
    std::sort(ns.begin(), ns.end());
    auto q = [&](double p) { return ns[static_cast<size_t>(p * (ns.size() - 1))]; };
    std::printf("  %-34s %8zu  median %7.0f  p99 %7.0f  max %8.0f ns\n", what, ns.size(), q(0.5),
                q(0.99), ns.back());
  }
};

double ns_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
}

void run(bool adapt, double seconds) {
  skid::PlantParams pp;  // the mismatched plant of docs/estimation.md, 100 ms VSLAM latency
  pp.wheel_radius_m = 0.48;
  pp.icr_expansion = 1.5;
  pp.lateral_slip_gain = 0.15;
  pp.vslam_latency_s = 0.1;
  skid::Plant plant(pp, skid::Pose(0.0, 0.0, 0.3));
  skid::EstimatorParams ep;
  ep.adapt = adapt;
  skid::Estimator est{skid::PlatformParams(), ep};
  const long n = static_cast<long>(seconds * pp.loop_rate_hz);
  Stats wheel, fix, estimate, cycle;
  wheel.ns.reserve(n);
  estimate.ns.reserve(n);
  cycle.ns.reserve(n);
  fix.ns.reserve(static_cast<size_t>(seconds * pp.vslam_rate_hz) + 16);
  double sink = 0.0;
  for (long k = 0; k < n; ++k) {
    const double t = plant.time_s();
    plant.set_command(skid::WheelSpeeds(0.5 + 0.25 * std::sin(0.5 * t), 0.35 - 0.2 * std::sin(0.3 * t)));
    plant.step();
    const auto m = plant.measure_wheel_speeds();
    const skid::WheelSpeeds w(0.5 * (m[1] + m[2]), 0.5 * (m[0] + m[3]));
    double total = 0.0;
    auto t0 = Clock::now();
    est.add_wheel_speeds(plant.time_s(), w);
    double d = ns_since(t0);
    wheel.ns.push_back(d);
    total += d;
    skid::VslamFix f;
    while (plant.poll_vslam(&f)) {
      t0 = Clock::now();
      est.add_pose(f.capture_time_s, f.pose);
      d = ns_since(t0);
      fix.ns.push_back(d);
      total += d;
    }
    t0 = Clock::now();
    sink += est.estimate(plant.time_s()).x() + est.model_slip().radius_scale;
    d = ns_since(t0);
    estimate.ns.push_back(d);
    total += d;
    cycle.ns.push_back(total);
  }
  std::printf("adapt %s (%.0f s simulated, 1 kHz wheels, 20 Hz fixes, 100 ms latency):\n",
              adapt ? "on" : "off", seconds);
  wheel.print("add_wheel_speeds (prediction)");
  fix.print("add_pose (gate, update, replay)");
  estimate.print("estimate + model_slip");
  cycle.print("per control cycle (all of the above)");
  if (sink == 12345.678) std::printf(" ");
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  if (!(seconds > 0.0 && seconds <= 3600.0)) {
    std::fprintf(stderr, "usage: estimator-bench [seconds simulated, (0, 3600]]\n");
    return 64;
  }
  run(true, seconds);
  run(false, seconds);
  return 0;
}
