// Writes the UDP traffic of a simulated platform as tcpdump would capture it on the daemon's host:
// WHEEL_COMMAND setpoints (an excitation sequence: drives, turns, spins, slow creeps near the dead
// zone, stops), the plant's WHEEL_SPEEDS at 1 kHz and its VSLAM POSEs, all from the simulated
// plant (src/plant/plant.cpp) with the parameters given. skid-identify's tests fit that capture and
// compare with the parameters printed here (the truth).
//
//   make_identify_log OUT.pcap SEED DURATION_S [key=value ...]   keys: the PlantParams below, and
//   port_base (the pose port; wheel speeds and commands on the next two, default 47601) and
//   host_base (the senders are 127.0.0.<host_base + 1, 2, 3> for daemon, plant and VSLAM,
//   default 0): a second daemon / simulator pair on the same host
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <random>
#include <string>

#include "support/pcap_writer.hpp"
#include "skid/plant.hpp"
#include "skid/protocol.hpp"

namespace {

using skid::PlantParams;

std::map<std::string, double*> param_table(PlantParams* p) {
  return {{"wheel_radius_m", &p->wheel_radius_m},
          {"half_track_m", &p->half_track_m},
          {"drive_time_constant_s", &p->drive_time_constant_s},
          {"drive_dead_zone_rad_s", &p->drive_dead_zone_rad_s},
          {"drive_max_accel_rad_s2", &p->drive_max_accel_rad_s2},
          {"vel_kp", &p->vel_kp},
          {"vel_ki", &p->vel_ki},
          {"vel_feedforward", &p->vel_feedforward},
          {"dead_zone_compensation_rad_s", &p->dead_zone_compensation_rad_s},
          {"icr_expansion", &p->icr_expansion},
          {"lateral_slip_gain", &p->lateral_slip_gain},
          {"longitudinal_slip", &p->longitudinal_slip},
          {"wheel_speed_noise_rad_s", &p->wheel_speed_noise_rad_s},
          {"vslam_position_noise_m", &p->vslam_position_noise_m},
          {"vslam_heading_noise_rad", &p->vslam_heading_noise_rad},
          {"vslam_latency_s", &p->vslam_latency_s},
          {"vslam_dropout_probability", &p->vslam_dropout_probability}};
}

// Uniform in [lo, hi) from raw 64-bit draws: the same on every standard library.
double uniform(std::mt19937_64& g, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(g() >> 11) * 0x1.0p-53;
}

// Setpoints [right, left] of the next excitation segment, from the nominal geometry.
void next_segment(std::mt19937_64& g, double r_m, double c_m, double* right, double* left) {
  const double kind = uniform(g, 0.0, 1.0);
  if (kind < 0.45) {  // drive and turn
    const double v = uniform(g, 0.08, 0.45), w = uniform(g, -0.2, 0.2);
    *right = (v + w * c_m) / r_m;
    *left = (v - w * c_m) / r_m;
  } else if (kind < 0.65) {  // creep near the dead zone
    *right = uniform(g, 0.0, 0.2);
    *left = uniform(g, 0.0, 0.2);
  } else if (kind < 0.85) {  // spin in place
    const double s = uniform(g, -0.4, 0.4);
    *right = s;
    *left = -s;
  } else {  // stand
    *right = *left = 0.0;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: make_identify_log OUT.pcap SEED DURATION_S [key=value ...]\n");
    return 64;
  }
  const std::string out = argv[1];
  const unsigned long seed = std::strtoul(argv[2], nullptr, 10);
  const double duration_s = std::strtod(argv[3], nullptr);
  PlantParams p;
  p.seed = seed;
  double port_base = 47601, host_base = 0;
  auto table = param_table(&p);
  table["port_base"] = &port_base;
  table["host_base"] = &host_base;
  for (int i = 4; i < argc; ++i) {
    const char* eq = std::strchr(argv[i], '=');
    auto it = eq ? table.find(std::string(argv[i], static_cast<std::size_t>(eq - argv[i]))) : table.end();
    if (it == table.end()) {
      std::fprintf(stderr, "make_identify_log: unknown parameter %s\n", argv[i]);
      return 64;
    }
    *it->second = std::strtod(eq + 1, nullptr);
  }
  std::string error;
  if (!p.IsValid(&error) || !(duration_s > 0.0)) {
    std::fprintf(stderr, "make_identify_log: %s\n", error.empty() ? "duration" : error.c_str());
    return 64;
  }

  skid::Plant plant(p, skid::Pose::Zero());
  skid::testing::PcapWriter cap(out);
  if (!cap.ok()) return 73;
  std::mt19937_64 g(seed ^ 0x5EED1DULL);
  const uint32_t host = 0x7F000000u + static_cast<uint32_t>(host_base);
  const uint32_t daemon_ip = host + 1, plant_ip = host + 2, vslam_ip = host + 3;
  const auto pose_port = static_cast<uint16_t>(port_base), wheel_port = static_cast<uint16_t>(port_base + 1),
             command_port = static_cast<uint16_t>(port_base + 2);
  uint8_t buf[skid::protocol::kMaxMessageSize];
  uint32_t wseq = 0, pseq = 0, cseq = 0;
  double right = 0.0, left = 0.0, next_change_s = 2.0;
  const double r_nom = 0.5, c_nom = 0.95;  // the excitation only needs plausible speeds
  const int steps = static_cast<int>(std::lround(duration_s * p.loop_rate_hz));
  for (int k = 0; k < steps; ++k) {
    const double t = plant.time_s();
    if (t >= next_change_s) {
      next_segment(g, r_nom, c_nom, &right, &left);
      next_change_s += uniform(g, 1.5, 4.0);
    }
    skid::protocol::WheelCommandMessage cmd;
    cmd.sequence = ++cseq;
    cmd.sender_time_ns = static_cast<uint64_t>(std::llround(t * 1e9));
    cmd.right_rad_s = right;
    cmd.left_rad_s = left;
    cmd.mode = skid::protocol::CommandMode::kRun;
    cmd.pose_sequence = pseq;
    cmd.wheel_sequence = wseq;
    std::size_t n = skid::protocol::encode(cmd, buf, sizeof buf);
    cap.add(t + 0.0002, daemon_ip, command_port, buf, n);  // the daemon sends 0.2 ms into its cycle

    plant.set_command(skid::WheelSpeeds(right, left));
    plant.step();
    const double ts = plant.time_s();
    skid::protocol::WheelSpeedsMessage w;
    w.sequence = ++wseq;
    w.sample_time_ns = w.sender_time_ns = static_cast<uint64_t>(std::llround(ts * 1e9));
    w.wheel_rad_s = plant.measure_wheel_speeds();
    n = skid::protocol::encode(w, buf, sizeof buf);
    cap.add(ts + 0.0001, plant_ip, wheel_port, buf, n);
    skid::VslamFix fix;
    while (plant.poll_vslam(&fix)) {
      skid::protocol::PoseMessage pm;
      pm.sequence = ++pseq;
      pm.sender_time_ns = static_cast<uint64_t>(std::llround(fix.delivery_time_s * 1e9));
      pm.capture_time_ns = static_cast<uint64_t>(std::llround(fix.capture_time_s * 1e9));
      pm.x_m = fix.pose(0);
      pm.y_m = fix.pose(1);
      pm.alpha_rad = fix.pose(2);
      n = skid::protocol::encode(pm, buf, sizeof buf);
      cap.add(fix.delivery_time_s + 0.0003, vslam_ip, pose_port, buf, n);
    }
  }
  cap.close();
  // The truth, as skid-identify names it (an effective radius absorbs the longitudinal slip).
  std::printf("{\"effective_wheel_radius_m\": %.9g, \"half_track_m\": %.9g, \"icr_expansion\": %.9g, "
              "\"lateral_slip_gain\": %.9g, \"drive_time_constant_s\": %.9g, "
              "\"drive_dead_zone_rad_s\": %.9g, \"vel_kp\": %.9g, \"vel_ki\": %.9g}\n",
              p.wheel_radius_m * (1.0 - p.longitudinal_slip), p.half_track_m, p.icr_expansion,
              p.lateral_slip_gain, p.drive_time_constant_s, p.drive_dead_zone_rad_s, p.vel_kp,
              p.vel_ki);
  return 0;
}
