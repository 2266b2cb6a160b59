// The process sections of the applications' config files: their checks, and their reading in the
// core's pass (ConfigExtension; the keys are the structs' for_each_field in app_config.hpp).
#include "app_config/app_config.hpp"

#include <arpa/inet.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include "config/config_section.hpp"
#include "skid/check.hpp"
#include "skid/names.hpp"

namespace skid {
namespace {

void check_port(Check& c, const std::string& key, int v) { c.int_range(key, v, 1, 65535); }

void check_ipv4(Check& c, const std::string& key, const std::string& v) {
  c.require_text(key, is_ipv4_address(v), "an IPv4 address like 127.0.0.1", "'" + v + "'");
}

void check_distinct_ports(Check& c, const std::string& key_a, int a, const std::string& key_b,
                          int b) {
  c.require_int(key_a, a != b, "different from " + c.key_name(key_b), a);
}
bool is_loopback(const std::string& a) { return a.rfind("127.", 0) == 0; }
// Two endpoints that may be on this host (so their ports could collide).
bool same_host(const std::string& a, const std::string& b) {
  return a == b || a == "0.0.0.0" || b == "0.0.0.0" || (is_loopback(a) && is_loopback(b));
}

void check(Check& c, const protocol::Limits& l) {
  std::string m;
  c.adopt(l.IsValid(&m), m);
}

void check(Check& c, const RealtimeParams& r) {
  c.int_range("realtime.fifo_priority", r.fifo_priority, 0, 99);
  c.int_range("realtime.cpu_affinity", r.cpu_affinity, -1, 1023);
}

void check(Check& c, const StatusParams& s) {
  c.range("status.interval_s", s.interval_s, 0.0, 3600.0, /*lo_open=*/true);
  c.non_negative("status.warn_throttle_s", s.warn_throttle_s);
  static const char* const kLevels[] = {"trace", "debug", "info", "warn", "error", "off"};
  c.require_text("status.log_level",
                 std::any_of(std::begin(kLevels), std::end(kLevels),
                             [&](const char* l) { return s.log_level == l; }),
                 "one of trace | debug | info | warn | error | off", "'" + s.log_level + "'");
}

// The key file itself (type, mode, owner, size) is checked when it is loaded at start-up and by
// --check-config (src/app_config/auth_key.hpp); here only its name.
void check(Check& c, const AuthParams& a) {
  c.require_text("auth.key_file", a.key_file.empty() || a.key_file[0] == '/',
                 "an absolute path or empty (authentication off)", "'" + a.key_file + "'");
}

void check_senders(Check& c, const std::vector<std::string>& senders) {
  for (std::size_t i = 0; i < senders.size(); ++i) {
    AllowedSender a;
    c.require_text(Check::indexed("allowed_senders", static_cast<int>(i)),
                   parse_allowed_sender(senders[i], &a), kAllowedSenderRule, "'" + senders[i] + "'");
  }
}

// Reads "daemon" and "simulator" into the staged AppConfig of one apply.
class ProcessSections final : public ConfigExtension {
 public:
  explicit ProcessSections(AppConfig* staged) : staged_(staged) {}
  void read(config_yaml::Section& root) override {
    config_yaml::FieldReader r(&root);
    staged_->for_each_process_section(r);
  }
  bool validate(const SkidConfig& core, std::string* error) const override;

 private:
  AppConfig* staged_;
};

}  // namespace

// As the sockets read it (inet_pton, which Boost.Asio's make_address uses): dotted quad only,
// no leading zeros ("010.0.0.1" is octal to inet_aton and rejected by inet_pton).
bool is_ipv4_address(const std::string& text) {
  in_addr a;
  return ::inet_pton(AF_INET, text.c_str(), &a) == 1;
}

// --- allow-list ------------------------------------------------------------------------------
namespace {
// Decimal 1..65535, digits only.
bool parse_port(const std::string& t, uint16_t* port) {
  if (t.empty() || t.size() > 5 || !std::all_of(t.begin(), t.end(), [](char ch) { return ch >= '0' && ch <= '9'; }))
    return false;
  const long v = std::stol(t);
  if (v < 1 || v > 65535) return false;
  *port = static_cast<uint16_t>(v);
  return true;
}
}  // namespace

bool parse_allowed_sender(const std::string& text, AllowedSender* out) {
  AllowedSender a;
  std::string host = text;
  if (!text.empty() && text[0] == '[') {  // [v6] or [v6]:port
    const std::size_t close = text.find(']');
    if (close == std::string::npos) return false;
    host = text.substr(1, close - 1);
    const std::string rest = text.substr(close + 1);
    if (!rest.empty() && (rest[0] != ':' || !parse_port(rest.substr(1), &a.port))) return false;
    a.v6 = true;
  } else if (std::count(text.begin(), text.end(), ':') == 1) {  // v4:port
    const std::size_t colon = text.find(':');
    host = text.substr(0, colon);
    if (!parse_port(text.substr(colon + 1), &a.port)) return false;
  } else {
    a.v6 = text.find(':') != std::string::npos;  // a bare v6 address (no port)
  }
  if (::inet_pton(a.v6 ? AF_INET6 : AF_INET, host.c_str(), a.address.data()) != 1) return false;
  *out = a;
  return true;
}

bool sender_allowed(const std::vector<AllowedSender>& list, bool v6, const uint8_t* address,
                    uint16_t port) {
  if (list.empty()) return true;
  const std::size_t n = v6 ? 16 : 4;
  for (const AllowedSender& a : list) {
    if (a.v6 != v6 || (a.port != 0 && a.port != port)) continue;
    if (std::equal(address, address + n, a.address.begin())) return true;
  }
  return false;
}

bool SafetyParams::IsValid(std::string* error) const {
  Check c("", error);
  c.range("control_rate_hz", control_rate_hz, 0.0, 10000.0, /*lo_open=*/true);
  // A pose is the only absolute position: older than 1 s (10 VSLAM periods at 10 Hz) it no
  // longer describes where the platform is; odometry_limit_s covers the gap after it.
  c.range("pose_timeout_s", pose_timeout_s, 0.0, 1.0, /*lo_open=*/true);
  // Skid-steer odometry drifts with slip; 5 s at the top speed is metres of dead reckoning
  // next to a 6 t machine.
  c.range("odometry_limit_s", odometry_limit_s, 0.0, 5.0);
  // The low-level loop sends at 1 kHz: 0.5 s is 500 lost samples, during which the daemon
  // coasts on its plan and then decelerates (docs/safety.md); at the top wheel speed the
  // platform covers about 0.2 m in that time.
  c.range("wheel_timeout_s", wheel_timeout_s, 0.0, 0.5, /*lo_open=*/true);
  c.int_range("max_consecutive_failures", max_consecutive_failures, 1, 1000000);
  // A fault must have held for a while before RUN again, but not so long that an operator
  // cannot tell recovery from a hang.
  c.range("recovery_hold_s", recovery_hold_s, 0.0, 60.0);
  c.positive("decel_rad_s2", decel_rad_s2);
  // Start gate and graded wheel-speed reaction (docs/safety.md).
  // Above wheel_timeout_s it acts as wheel_timeout_s (no DECEL window).
  c.range("wheel_predict_s", wheel_predict_s, 0.0, 60.0);
  c.range("start.max_position_error_m", start.max_position_error_m, 0.0, 100.0, /*lo_open=*/true);
  c.range("start.max_heading_error_rad", start.max_heading_error_rad, 0.0, 3.14159265358979, true);
  // The guard must leave room for the start gate's own limit (a rejoin at the gate's edge is
  // on the path) and stop a 6 t platform within metres, not tens of metres.
  c.range("max_path_error_m", max_path_error_m, 0.0, 5.0, /*lo_open=*/true);
  c.range("max_path_heading_error_rad", max_path_heading_error_rad, 0.0, 3.14159265358979, true);
  c.range("path_error_persist_s", path_error_persist_s, 0.0, 2.0);
  if (c.ok()) {
    c.require("max_path_error_m", max_path_error_m >= start.max_position_error_m,
              ">= start.max_position_error_m (" + number_text(start.max_position_error_m) +
                  "): a start the gate lets through must not trip the guard",
              max_path_error_m);
    c.require("max_path_heading_error_rad", max_path_heading_error_rad >= start.max_heading_error_rad,
              ">= start.max_heading_error_rad (" + number_text(start.max_heading_error_rad) +
                  "): a start the gate lets through must not trip the guard",
              max_path_heading_error_rad);
  }
  if (c.ok()) {
    // K failed solves in a row are commanded from a stale plan: at most 1 s of them.
    const double fail_s = max_consecutive_failures / control_rate_hz;
    c.require_int("max_consecutive_failures", fail_s <= 1.0,
                  "<= 1 s of cycles at control_rate_hz (" + number_text(control_rate_hz) + ")",
                  max_consecutive_failures);
  }
  return c.ok();
}

bool validate(const DaemonParams& d, std::string* error, const std::string& prefix) {
  Check c(prefix, error);
  check_ipv4(c, "bind_address", d.bind_address);
  check_port(c, "pose_port", d.pose_port);
  check_port(c, "wheel_port", d.wheel_port);
  check_ipv4(c, "command_address", d.command_address);
  check_port(c, "command_port", d.command_port);
  check_distinct_ports(c, "wheel_port", d.wheel_port, "pose_port", d.pose_port);
  if (same_host(d.command_address, d.bind_address)) {
    check_distinct_ports(c, "command_port", d.command_port, "pose_port", d.pose_port);
    check_distinct_ports(c, "command_port", d.command_port, "wheel_port", d.wheel_port);
  }
  check_senders(c, d.allowed_senders);
  std::string m;
  c.adopt(d.SafetyParams::IsValid(&m), m);
  c.range("sequence_restart_timeout_s", d.sequence_restart_timeout_s, 0.0, 3600.0, true);
  c.range("min_pose_quality", d.min_pose_quality, 0.0, 1.0);
  check(c, d.limits);
  check(c, d.realtime);
  check(c, d.status);
  check(c, d.auth);
  // 1 us bins of 8 bytes in each of the daemon's cycle histograms: 1e6 bins is 8 MB each,
  // tens of MB in all, allocated and locked at start (1e7 was 543 MiB).
  c.int_range("histogram_max_us", d.histogram_max_us, 1000, 1000000);
  c.int_range("max_send_failures", d.max_send_failures, 1, 1000000);
  if (d.receive_buffer_bytes != 0)  // 0: keep the kernel's default
    c.int_range("receive_buffer_bytes", d.receive_buffer_bytes, 4096, 1 << 28);
  if (c.ok() && d.control_rate_hz > 0) {
    const double period_s = 1.0 / d.control_rate_hz;
    c.require("wheel_timeout_s", d.wheel_timeout_s >= period_s,
              ">= one control period (" + number_text(period_s) + " s)", d.wheel_timeout_s);
  }
  return c.ok();
}

bool validate(const SimProcessParams& s, std::string* error, const std::string& prefix) {
  Check c(prefix, error);
  check_ipv4(c, "bind_address", s.bind_address);
  check_port(c, "command_port", s.command_port);
  check_ipv4(c, "pose_address", s.pose_address);
  check_port(c, "pose_port", s.pose_port);
  check_ipv4(c, "wheel_address", s.wheel_address);
  check_port(c, "wheel_port", s.wheel_port);
  if (same_host(s.pose_address, s.wheel_address)) {
    check_distinct_ports(c, "wheel_port", s.wheel_port, "pose_port", s.pose_port);
  }
  if (same_host(s.bind_address, s.pose_address)) {
    check_distinct_ports(c, "command_port", s.command_port, "pose_port", s.pose_port);
  }
  if (same_host(s.bind_address, s.wheel_address)) {
    check_distinct_ports(c, "command_port", s.command_port, "wheel_port", s.wheel_port);
  }
  check_senders(c, s.allowed_senders);
  c.range("wheel_rate_hz", s.wheel_rate_hz, 0.0, 100000.0, /*lo_open=*/true);
  c.range("command_timeout_s", s.command_timeout_s, 0.0, 60.0, /*lo_open=*/true);
  c.positive("brake_decel_rad_s2", s.brake_decel_rad_s2);
  c.non_negative("duration_s", s.duration_s);
  c.range("sequence_restart_timeout_s", s.sequence_restart_timeout_s, 0.0, 3600.0, true);
  check(c, s.limits);
  check(c, s.realtime);
  check(c, s.status);
  check(c, s.auth);
  return c.ok();
}

bool validate(const OperatorParams& o, std::string* error, const std::string& prefix) {
  Check c(prefix, error);
  const std::size_t colon = o.listen.rfind(':');
  const std::string host = colon == std::string::npos ? "" : o.listen.substr(0, colon);
  uint16_t port = 0;
  // Port 0: any free port (the bound one is logged): for test runs beside each other.
  const std::string port_text = colon == std::string::npos ? "" : o.listen.substr(colon + 1);
  c.require_text("listen", !host.empty() && (port_text == "0" || parse_port(port_text, &port)),
                 "HOST:PORT (127.0.0.1:50051, 0.0.0.0:50051, [::1]:50051; port 0: any free one)",
                 "'" + o.listen + "'");
  c.range("lease_timeout_s", o.lease_timeout_s, 0.0, 3600.0, /*lo_open=*/true);
  c.int_range("max_points", o.max_points, 2, 10000000);
  const std::pair<const char*, const std::string*> files[] = {
      {"tls_cert_file", &o.tls_cert_file}, {"tls_key_file", &o.tls_key_file}, {"token_file", &o.token_file}};
  for (const auto& [key, file] : files)
    c.require_text(key, file->empty() || (*file)[0] == '/', "an absolute path or empty", "'" + *file + "'");
  c.require_text("tls_key_file", o.tls_cert_file.empty() == o.tls_key_file.empty(),
                 "set together with operator.tls_cert_file", "'" + o.tls_key_file + "'");
  return c.ok();
}

namespace {

// DECEL ramps the wheel speeds to zero at decel_rad_s2: from ocp.u_max it ends within this.
constexpr double kMaxDecelTime_s = 10.0;
// The largest ocp.horizon the daemon's cycle budget admits (see validate_processes).
constexpr int kMaxHorizon = 200;

void check_async(Check& c, const SkidConfig& config, const DaemonParams& daemon);

// The process sections and their cross-checks with the core's (already valid) sections.
bool validate_processes(const SkidConfig& config, const DaemonParams& daemon,
                        const SimProcessParams& simulator, std::string* error) {
  if (!validate(daemon, error, "daemon")) return false;
  if (!validate(simulator, error, "simulator")) return false;
  Check c("", error);
  const double stage_rate_hz = 1.0 / config.ocp.stage_dt_s;
  c.require("daemon.control_rate_hz", 1.0 / daemon.control_rate_hz < config.ocp.stage_dt_s,
            "> 1 / ocp.stage_dt_s (" + number_text(stage_rate_hz) + " Hz)",
            daemon.control_rate_hz);
  const double vslam_period_s = 1.0 / config.plant.vslam_rate_hz;
  c.require("daemon.pose_timeout_s", daemon.pose_timeout_s > vslam_period_s,
            "> one VSLAM period 1 / plant.vslam_rate_hz (" + number_text(vslam_period_s) + " s)",
            daemon.pose_timeout_s);
  const double du_bound = std::min(-config.ocp.du_min.maxCoeff(), config.ocp.du_max.minCoeff());
  c.require("daemon.decel_rad_s2", daemon.decel_rad_s2 <= du_bound,
            "<= the smallest ocp.du_min / ocp.du_max magnitude (" + number_text(du_bound) + ")",
            daemon.decel_rad_s2);
  const double u_top = config.ocp.u_max.cwiseAbs().maxCoeff();
  c.require("daemon.decel_rad_s2", daemon.decel_rad_s2 * kMaxDecelTime_s >= u_top,
            ">= ocp.u_max / " + number_text(kMaxDecelTime_s) + " s (" +
                number_text(u_top / kMaxDecelTime_s) + "), so that DECEL ends within " +
                number_text(kMaxDecelTime_s) + " s",
            daemon.decel_rad_s2);
  // decode() accepts |value| < limit: a limit at or below what the OCP commands would reject
  // the daemon's own commands (simulator) or ordinary wheel speeds (RUN/STOP every 0.5 s).
  const struct {
    const char* key;
    double limit;
  } limits[] = {
      {"daemon.limits.max_abs_wheel_speed_rad_s", daemon.limits.max_abs_wheel_speed_rad_s},
      {"daemon.limits.max_abs_command_rad_s", daemon.limits.max_abs_command_rad_s},
      {"simulator.limits.max_abs_wheel_speed_rad_s", simulator.limits.max_abs_wheel_speed_rad_s},
      {"simulator.limits.max_abs_command_rad_s", simulator.limits.max_abs_command_rad_s},
  };
  for (const auto& l : limits) {
    c.require(l.key, l.limit > u_top, "> ocp.u_max (" + number_text(u_top) + ")", l.limit);
  }
  // Solver tolerances are relative measures of optimality: above 1 the start-up solve
  // "converges" to anything (1e308 retried every cycle).
  c.range("solver.tol", config.solver.common.tol, 0.0, 1.0, /*lo_open=*/true);
  c.range("solver.rti.qp_tol", config.solver.rti.qp_tol, 0.0, 1.0, /*lo_open=*/true);
  c.range("solver.rti.qp_tol_init", config.solver.rti.qp_tol_init, 0.0, 1.0, /*lo_open=*/true);
  // The cycle budget: the RTI step is linear in N, about 15 us at N = 30 (README); N = 200 keeps
  // it near 0.1 ms of a 1 ms cycle and the start-up solve and shutdown within seconds
  // (N = 10000 took 19 s to start).
  c.int_range("ocp.horizon", config.ocp.horizon, 2, kMaxHorizon);
  // Solver threading (docs/daemon.md, "Solver threading"); in sync mode these keys are unused.
  if (config.solver.threading == SolverThreading::kAsync) check_async(c, config, daemon);
  return c.ok();
}

void check_async(Check& c, const SkidConfig& config, const DaemonParams& daemon) {
  const AsyncSolverOptions& as = config.solver.async;
  const double period_s = 1.0 / daemon.control_rate_hz;
  // A plan is at least one period old when the command cycle takes it, and a plan older than an
  // OCP stage has lost the step its u_1 was chosen for.
  c.range("solver.async.max_plan_age_s", as.max_plan_age_s, 2.0 * period_s, config.ocp.stage_dt_s);
  c.require("solver.async.max_delay_s", as.max_delay_s <= as.max_plan_age_s,
            "<= solver.async.max_plan_age_s (" + number_text(as.max_plan_age_s) + " s)",
            as.max_delay_s);
  const int loop_prio = daemon.realtime.fifo_priority;
  c.require_int("solver.async.fifo_priority",
                as.fifo_priority == 0 || loop_prio == 0 || as.fifo_priority < loop_prio,
                "< daemon.realtime.fifo_priority (" + std::to_string(loop_prio) +
                    "): the command loop preempts the solver",
                as.fifo_priority);
  const int loop_cpu = daemon.realtime.cpu_affinity;
  c.require_int("solver.async.cpu_affinity",
                as.cpu_affinity < 0 || loop_cpu < 0 || as.cpu_affinity != loop_cpu,
                "different from daemon.realtime.cpu_affinity (" + std::to_string(loop_cpu) + ")",
                as.cpu_affinity);
}

}  // namespace

bool validate(const AppConfig& config, std::string* error) {
  return validate(static_cast<const SkidConfig&>(config), error) &&
         validate_processes(config, config.daemon, config.simulator, error) &&
         validate(config.operator_interface, error, "operator");
}

bool ProcessSections::validate(const SkidConfig& core, std::string* error) const {
  return validate_processes(core, staged_->daemon, staged_->simulator, error) &&
         skid::validate(staged_->operator_interface, error, "operator");
}

ConfigEntries config_entries(const AppConfig& config) {
  AppConfig copy = config;  // the walk takes pointers; in dump mode the readers only read them
  ConfigEntries out;
  config_yaml::Section s("", &out);
  config_yaml::FieldReader r(&s);
  copy.for_each_field(r);
  return out;
}

bool apply_config_yaml(const std::string& yaml_text, AppConfig* config, std::string* error) {
  AppConfig next = *config;  // all or nothing
  ProcessSections sections(&next);
  if (!apply_config_yaml(yaml_text, static_cast<SkidConfig*>(&next), error, &sections)) {
    return false;
  }
  *config = std::move(next);
  return true;
}

bool apply_config_file(const std::string& path, AppConfig* config, std::string* error) {
  AppConfig next = *config;
  ProcessSections sections(&next);
  if (!apply_config_file(path, static_cast<SkidConfig*>(&next), error, &sections)) return false;
  *config = std::move(next);
  return true;
}

}  // namespace skid
