// YAML -> SkidConfig: overlay, type checks and validation with errors that name the key.
#include "skid/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <utility>

namespace skid {
namespace {

// %g-like text of a number for messages ("0.05", "70000", "inf").
std::string num_text(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

// Levenshtein distance, for "did you mean" hints on unknown keys.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// Text of a scalar for error messages.
std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "an empty value";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "'" + n.Scalar() + "'";
}

// One YAML mapping bound to one struct. Each field reader records the key as known; finish()
// reports the first key that no reader asked for. The first error sticks: later calls do nothing.
class Section {
 public:
  Section(const YAML::Node& node, std::string path, std::string* error)
      : node_(node), path_(std::move(path)), error_(error) {
    if (node_.IsDefined() && !node_.IsNull() && !node_.IsMap()) {
      fail(path_ + ": expected a mapping of keys, got " + describe(node_));
    }
  }

  bool ok() const { return ok_; }

  void number(const char* key, double* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    double v;
    if (!to_double(n, &v)) {
      fail(name(key) + ": expected a number, got " + describe(n));
      return;
    }
    *out = v;
  }

  void integer(const char* key, int* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    int v;
    if (!scalar(n) || !YAML::convert<int>::decode(n, v)) {
      fail(name(key) + ": expected an integer, got " + describe(n));
      return;
    }
    *out = v;
  }

  void unsigned64(const char* key, std::uint64_t* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    unsigned long long v;
    const bool negative = scalar(n) && !n.Scalar().empty() && n.Scalar()[0] == '-';
    if (!scalar(n) || negative || !YAML::convert<unsigned long long>::decode(n, v)) {
      fail(name(key) + ": expected a non-negative integer, got " + describe(n));
      return;
    }
    *out = static_cast<std::uint64_t>(v);
  }

  void boolean(const char* key, bool* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    bool v;
    if (!scalar(n) || !YAML::convert<bool>::decode(n, v)) {
      fail(name(key) + ": expected true or false, got " + describe(n));
      return;
    }
    *out = v;
  }

  void text(const char* key, std::string* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    if (n.IsNull()) {  // `key:` or `key: ""` both mean empty text
      out->clear();
      return;
    }
    if (!scalar(n)) {
      fail(name(key) + ": expected text, got " + describe(n));
      return;
    }
    *out = n.Scalar();
  }

  // Fixed-size vector as a YAML list [a, b, ...].
  template <int N>
  void vector(const char* key, Eigen::Matrix<double, N, 1>* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    if (!n.IsSequence() || n.size() != static_cast<std::size_t>(N)) {
      fail(name(key) + ": expected a list of " + std::to_string(N) + " numbers, got " +
           (n.IsSequence() ? std::to_string(n.size()) + " items" : describe(n)));
      return;
    }
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      if (!to_double(n[static_cast<std::size_t>(i)], &v[i])) {
        fail(name(key) + "[" + std::to_string(i) + "]: expected a number, got " +
             describe(n[static_cast<std::size_t>(i)]));
        return;
      }
    }
    *out = v;
  }

  void text_list(const char* key, std::vector<std::string>* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    if (n.IsNull()) {
      out->clear();
      return;
    }
    if (!n.IsSequence()) {
      fail(name(key) + ": expected a list, got " + describe(n));
      return;
    }
    std::vector<std::string> v;
    for (std::size_t i = 0; i < n.size(); ++i) {
      if (!scalar(n[i])) {
        fail(name(key) + "[" + std::to_string(i) + "]: expected text, got " + describe(n[i]));
        return;
      }
      v.push_back(n[i].Scalar());
    }
    *out = std::move(v);
  }

  // Mapping of name -> scalar, merged into *out (entries given replace entries of the same name).
  void text_map(const char* key, std::map<std::string, std::string>* out) {
    YAML::Node n;
    if (!take(key, &n)) return;
    if (n.IsNull()) return;
    if (!n.IsMap()) {
      fail(name(key) + ": expected a mapping of name: value, got " + describe(n));
      return;
    }
    for (const auto& kv : n) {
      const std::string k = kv.first.Scalar();
      if (!scalar(kv.second)) {
        fail(name(key) + "." + k + ": expected a scalar value, got " + describe(kv.second));
        return;
      }
      (*out)[k] = kv.second.Scalar();
    }
  }

  template <typename E>
  void enumeration(const char* key, E* out, std::initializer_list<std::pair<const char*, E>> names) {
    YAML::Node n;
    if (!take(key, &n)) return;
    std::string all;
    for (const auto& p : names) {
      if (scalar(n) && n.Scalar() == p.first) {
        *out = p.second;
        return;
      }
      all += (all.empty() ? "" : " | ") + std::string(p.first);
    }
    fail(name(key) + ": expected one of " + all + ", got " + describe(n));
  }

  // A key that moved to new_key (relative to this section): present is an error naming new_key.
  void moved(const char* key, const char* new_key) {
    YAML::Node n;
    if (take(key, &n)) fail(name(key) + ": moved to " + name(new_key));
  }

  // A nested mapping (a missing one is empty: everything keeps its value).
  Section sub(const char* key) {
    known_.insert(key);
    YAML::Node n;
    if (ok_ && node_.IsMap()) n = node_[key];
    Section s(n, name(key), error_);
    if (!ok_) s.ok_ = false;
    if (!s.ok_) ok_ = false;
    return s;
  }
  // Propagate a nested section's result back.
  void merge(const Section& s) {
    if (!s.ok_) ok_ = false;
  }

  // Every key must have been read by some reader.
  void finish() {
    if (!ok_ || !node_.IsMap()) return;
    std::set<std::string> seen;
    for (const auto& kv : node_) {
      const std::string k = kv.first.Scalar();
      if (!seen.insert(k).second) {  // yaml-cpp would silently use the first of the two
        fail("duplicate key '" + name(k.c_str()) + "'");
        return;
      }
      if (known_.count(k)) continue;
      // Suggest a close spelling: at most 2 edits, or an abbreviation of a known key.
      std::string hint;
      std::size_t best = 3;
      for (const auto& cand : known_) {
        std::size_t d = edit_distance(k, cand);
        if (d >= 3 && k.size() >= 3 && cand.rfind(k, 0) == 0) d = 2;
        if (d < best) {
          best = d;
          hint = " (did you mean '" + name(cand.c_str()) + "'?)";
        }
      }
      fail("unknown key '" + name(k.c_str()) + "'" + hint);
      return;
    }
  }

 private:
  static bool scalar(const YAML::Node& n) { return n.IsDefined() && n.IsScalar(); }

  static bool to_double(const YAML::Node& n, double* v) {
    return scalar(n) && YAML::convert<double>::decode(n, *v);
  }

  std::string name(const char* key) const { return path_.empty() ? key : path_ + "." + key; }

  // Marks key as known; true when present and nothing failed yet.
  bool take(const char* key, YAML::Node* n) {
    known_.insert(key);
    if (!ok_ || !node_.IsMap()) return false;
    const YAML::Node v = node_[key];
    if (!v.IsDefined()) return false;
    *n = v;  // `key:` (null) is for the reader to judge: empty text, or a type error
    return true;
  }

  void fail(const std::string& m) {
    if (ok_ && error_) *error_ = m;
    ok_ = false;
  }

  YAML::Node node_;
  std::string path_;
  std::string* error_;
  bool ok_ = true;
  std::set<std::string> known_;
};

// --- one reader per struct (keys = field names) -----------------------------------------------

void read(Section& s, PlatformParams* p) {
  s.number("wheel_radius_m", &p->wheel_radius_m);
  s.number("half_track_m", &p->half_track_m);
  s.number("half_wheelbase_m", &p->half_wheelbase_m);
  s.number("dead_zone_rad_s", &p->dead_zone_rad_s);
  s.number("dead_zone_width_rad_s", &p->dead_zone_width_rad_s);
}

void read(Section& s, OcpParams* p) {
  s.integer("horizon", &p->horizon);
  s.number("stage_dt_s", &p->stage_dt_s);
  s.enumeration("integrator", &p->integrator,
                {{"euler", Integrator::kEuler}, {"rk4", Integrator::kRk4}});
  s.vector("q_pose", &p->q_pose);
  s.vector("q_rate", &p->q_rate);
  s.vector("r_effort", &p->r_effort);
  s.vector("q_pose_terminal", &p->q_pose_terminal);
  s.vector("q_rate_terminal", &p->q_rate_terminal);
  s.enumeration("effort", &p->effort,
                {{"absolute", EffortTerm::kAbsolute}, {"deviation", EffortTerm::kDeviation}});
  s.vector("u_min", &p->u_min);
  s.vector("u_max", &p->u_max);
  s.vector("du_min", &p->du_min);
  s.vector("du_max", &p->du_max);
  s.vector("x_min", &p->x_min);
  s.vector("x_max", &p->x_max);
}

void read(Section& s, SolverParams* p) {
  s.enumeration("backend", &p->backend,
                {{"ipopt", SolverBackend::kIpopt}, {"rti", SolverBackend::kRti}});
  s.number("tol", &p->common.tol);
  s.integer("max_iter_init", &p->common.max_iter_init);
  s.integer("max_iter", &p->common.max_iter);
  Section r = s.sub("rti");
  r.integer("qp_max_iter", &p->rti.qp_max_iter);
  r.number("qp_tol", &p->rti.qp_tol);
  r.number("qp_tol_init", &p->rti.qp_tol_init);
  r.finish();
  s.merge(r);
  Section i = s.sub("ipopt");
  i.enumeration("hessian", &p->ipopt.hessian,
                {{"limited-memory", HessianMode::kLimitedMemory},
                 {"exact", HessianMode::kExact},
                 {"gauss-newton", HessianMode::kGaussNewton}});
  i.text_map("options", &p->ipopt.options);
  i.finish();
  s.merge(i);
  s.moved("hessian", "ipopt.hessian");
  s.moved("qp_max_iter", "rti.qp_max_iter");
  s.moved("qp_tol", "rti.qp_tol");
  s.moved("qp_tol_init", "rti.qp_tol_init");
  s.moved("ipopt_options", "ipopt.options");
}

void read(Section& s, EstimatorParams* p) {
  s.number("history_s", &p->history_s);
  s.integer("wheel_rate_hz", &p->wheel_rate_hz);
  s.number("max_odometry_gap_s", &p->max_odometry_gap_s);
  s.number("fix_gain", &p->fix_gain);
}

void read(Section& s, PlantParams* p) {
  s.number("wheel_radius_m", &p->wheel_radius_m);
  s.number("half_track_m", &p->half_track_m);
  s.number("drive_time_constant_s", &p->drive_time_constant_s);
  s.number("drive_dead_zone_rad_s", &p->drive_dead_zone_rad_s);
  s.number("drive_max_speed_rad_s", &p->drive_max_speed_rad_s);
  s.number("drive_max_accel_rad_s2", &p->drive_max_accel_rad_s2);
  s.number("loop_rate_hz", &p->loop_rate_hz);
  s.number("vel_kp", &p->vel_kp);
  s.number("vel_ki", &p->vel_ki);
  s.number("vel_feedforward", &p->vel_feedforward);
  s.number("vel_integral_limit_rad_s", &p->vel_integral_limit_rad_s);
  s.number("dead_zone_compensation_rad_s", &p->dead_zone_compensation_rad_s);
  s.number("icr_expansion", &p->icr_expansion);
  s.number("lateral_slip_gain", &p->lateral_slip_gain);
  s.number("longitudinal_slip", &p->longitudinal_slip);
  s.number("wheel_speed_noise_rad_s", &p->wheel_speed_noise_rad_s);
  s.number("vslam_rate_hz", &p->vslam_rate_hz);
  s.number("vslam_position_noise_m", &p->vslam_position_noise_m);
  s.number("vslam_heading_noise_rad", &p->vslam_heading_noise_rad);
  s.number("vslam_latency_s", &p->vslam_latency_s);
  s.number("vslam_dropout_probability", &p->vslam_dropout_probability);
  s.unsigned64("seed", &p->seed);
}

void read(Section& s, SimParams* p) {
  s.number("control_rate_hz", &p->control_rate_hz);
  s.number("duration_s", &p->duration_s);
  s.vector("initial_offset", &p->initial_offset);
}

void read(Section& s, CircleParams* p) {
  s.number("diameter_m", &p->diameter_m);
  s.number("speed_mps", &p->speed_mps);
  s.number("laps", &p->laps);
  s.vector("center_m", &p->center_m);
  s.number("ramp_s", &p->ramp_s);
}

void read(Section& s, LemniscateParams* p) {
  s.number("half_length_m", &p->half_length_m);
  s.number("half_width_m", &p->half_width_m);
  s.number("period_s", &p->period_s);
  s.integer("laps", &p->laps);
  s.number("ramp_s", &p->ramp_s);
}

void read(Section& s, TrajectoryConfig* p) {
  s.text("name", &p->name);
  Section c = s.sub("circle");
  read(c, &p->circle);
  c.finish();
  s.merge(c);
  Section l = s.sub("lemniscate");
  read(l, &p->lemniscate);
  l.finish();
  s.merge(l);
  s.integer("multi_laps", &p->multi_laps);
}

void read(Section& s, protocol::Limits* p) {
  s.number("max_abs_position_m", &p->max_abs_position_m);
  s.number("max_abs_heading_rad", &p->max_abs_heading_rad);
  s.number("max_abs_wheel_speed_rad_s", &p->max_abs_wheel_speed_rad_s);
  s.number("max_abs_command_rad_s", &p->max_abs_command_rad_s);
}

void read(Section& s, RealtimeParams* p) {
  s.integer("fifo_priority", &p->fifo_priority);
  s.integer("cpu_affinity", &p->cpu_affinity);
  s.boolean("lock_memory", &p->lock_memory);
}

void read(Section& s, StatusParams* p) {
  s.number("interval_s", &p->interval_s);
  s.text("log_level", &p->log_level);
  s.text("log_file", &p->log_file);
  s.number("warn_throttle_s", &p->warn_throttle_s);
}

template <typename T>
void read_sub(Section& parent, const char* key, T* p) {
  Section s = parent.sub(key);
  read(s, p);
  s.finish();
  parent.merge(s);
}

void read(Section& s, DaemonParams* p) {
  s.text("bind_address", &p->bind_address);
  s.integer("pose_port", &p->pose_port);
  s.integer("wheel_port", &p->wheel_port);
  s.text("command_address", &p->command_address);
  s.integer("command_port", &p->command_port);
  s.text_list("allowed_senders", &p->allowed_senders);
  s.number("control_rate_hz", &p->control_rate_hz);
  s.number("pose_timeout_s", &p->pose_timeout_s);
  s.number("odometry_limit_s", &p->odometry_limit_s);
  s.number("wheel_timeout_s", &p->wheel_timeout_s);
  s.integer("max_consecutive_fallbacks", &p->max_consecutive_fallbacks);
  s.number("recovery_hold_s", &p->recovery_hold_s);
  s.number("decel_rad_s2", &p->decel_rad_s2);
  s.number("sequence_restart_timeout_s", &p->sequence_restart_timeout_s);
  s.number("min_pose_quality", &p->min_pose_quality);
  read_sub(s, "limits", &p->limits);
  read_sub(s, "realtime", &p->realtime);
  read_sub(s, "status", &p->status);
  s.integer("histogram_max_us", &p->histogram_max_us);
}

void read(Section& s, SimProcessParams* p) {
  s.text("bind_address", &p->bind_address);
  s.integer("command_port", &p->command_port);
  s.text("pose_address", &p->pose_address);
  s.integer("pose_port", &p->pose_port);
  s.text("wheel_address", &p->wheel_address);
  s.integer("wheel_port", &p->wheel_port);
  s.text_list("allowed_senders", &p->allowed_senders);
  s.number("wheel_rate_hz", &p->wheel_rate_hz);
  s.number("command_timeout_s", &p->command_timeout_s);
  s.number("brake_decel_rad_s2", &p->brake_decel_rad_s2);
  s.number("duration_s", &p->duration_s);
  s.number("sequence_restart_timeout_s", &p->sequence_restart_timeout_s);
  read_sub(s, "limits", &p->limits);
  read_sub(s, "realtime", &p->realtime);
  read_sub(s, "status", &p->status);
}

void read(Section& s, SkidConfig* c) {
  read_sub(s, "platform", &c->platform);
  read_sub(s, "ocp", &c->ocp);
  read_sub(s, "solver", &c->solver);
  read_sub(s, "estimator", &c->estimator);
  read_sub(s, "plant", &c->plant);
  read_sub(s, "sim", &c->sim);
  read_sub(s, "trajectory", &c->trajectory);
  read_sub(s, "daemon", &c->daemon);
  read_sub(s, "simulator", &c->simulator);
}

// --- validation helpers -----------------------------------------------------------------------

// Collects the first failure; every message starts with the full key.
class Checker {
 public:
  Checker(std::string prefix, std::string* error) : prefix_(std::move(prefix)), error_(error) {}
  bool ok() const { return ok_; }

  void fail(const std::string& key, const std::string& what) {
    if (ok_ && error_) *error_ = key_name(key) + ": " + what;
    ok_ = false;
  }
  // lo < v (strict) or lo <= v; v <= hi. Non-finite always fails.
  void range(const std::string& key, double v, double lo, bool lo_strict, double hi) {
    if (!ok_) return;
    const bool good = std::isfinite(v) && (lo_strict ? v > lo : v >= lo) && v <= hi;
    if (good) return;
    if (hi == std::numeric_limits<double>::max()) {
      fail(key, std::string("must be finite and ") + (lo_strict ? "> " : ">= ") + num_text(lo) +
                    ", got " + num_text(v));
    } else {
      fail(key, std::string("must be in ") + (lo_strict ? "(" : "[") + num_text(lo) + ", " +
                    num_text(hi) + "], got " + num_text(v));
    }
  }
  void positive(const std::string& key, double v) {
    range(key, v, 0.0, true, std::numeric_limits<double>::max());
  }
  void non_negative(const std::string& key, double v) {
    range(key, v, 0.0, false, std::numeric_limits<double>::max());
  }
  void int_range(const std::string& key, long v, long lo, long hi) {
    if (!ok_ || (v >= lo && v <= hi)) return;
    fail(key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                  std::to_string(v));
  }
  void port(const std::string& key, int v) { int_range(key, v, 1, 65535); }
  void ipv4(const std::string& key, const std::string& v) {
    if (!ok_ || is_ipv4_address(v)) return;
    fail(key, "must be an IPv4 address like 127.0.0.1, got '" + v + "'");
  }
  void distinct_ports(const std::string& key_a, int a, const std::string& key_b, int b) {
    if (!ok_ || a != b) return;
    fail(key_a, "must differ from " + key_name(key_b) + " (" + std::to_string(b) + ")");
  }
  std::string key_name(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }

 private:
  std::string prefix_;
  std::string* error_;
  bool ok_ = true;
};

bool is_loopback(const std::string& a) { return a.rfind("127.", 0) == 0; }
// Two endpoints that may be on this host (so their ports could collide).
bool same_host(const std::string& a, const std::string& b) {
  return a == b || a == "0.0.0.0" || b == "0.0.0.0" || (is_loopback(a) && is_loopback(b));
}

void check(Checker& c, const protocol::Limits& l) {
  c.positive("limits.max_abs_position_m", l.max_abs_position_m);
  c.positive("limits.max_abs_heading_rad", l.max_abs_heading_rad);
  c.positive("limits.max_abs_wheel_speed_rad_s", l.max_abs_wheel_speed_rad_s);
  c.positive("limits.max_abs_command_rad_s", l.max_abs_command_rad_s);
}

void check(Checker& c, const RealtimeParams& r) {
  c.int_range("realtime.fifo_priority", r.fifo_priority, 0, 99);
  c.int_range("realtime.cpu_affinity", r.cpu_affinity, -1, 1023);
}

void check(Checker& c, const StatusParams& s) {
  c.range("status.interval_s", s.interval_s, 0.0, true, 3600.0);
  c.non_negative("status.warn_throttle_s", s.warn_throttle_s);
  static const char* const kLevels[] = {"trace", "debug", "info", "warn", "error", "off"};
  if (c.ok() && std::none_of(std::begin(kLevels), std::end(kLevels),
                             [&](const char* l) { return s.log_level == l; })) {
    c.fail("status.log_level",
           "must be one of trace | debug | info | warn | error | off, got '" + s.log_level + "'");
  }
}

void check_senders(Checker& c, const std::vector<std::string>& senders) {
  for (std::size_t i = 0; i < senders.size(); ++i) {
    c.ipv4("allowed_senders[" + std::to_string(i) + "]", senders[i]);
  }
}

// An owner's IsValid message, with the section prefix added when the owner left it out.
bool owner_valid(bool ok, const std::string& section, const std::string& owner_msg,
                 std::string* error) {
  if (ok) return true;
  if (error) {
    std::string msg = owner_msg.empty() ? "invalid (no detail given)" : owner_msg;
    if (msg.rfind(section + ".", 0) != 0 && msg.rfind(section + ":", 0) != 0) {
      msg = section + "." + msg;
    }
    *error = msg;
  }
  return false;
}

bool read_document(const YAML::Node& root, SkidConfig* config, std::string* error) {
  if (!root.IsDefined() || root.IsNull()) return validate(*config, error);  // empty file
  if (!root.IsMap()) {
    if (error) *error = "config: expected a mapping of sections (platform, ocp, ...) at the top";
    return false;
  }
  Section s(root, "", error);
  read(s, config);
  s.finish();
  if (!s.ok()) return false;
  return validate(*config, error);
}

}  // namespace

bool is_ipv4_address(const std::string& text) {
  int parts = 0;
  std::size_t i = 0;
  while (true) {
    std::size_t digits = 0;
    int value = 0;
    while (i < text.size() && text[i] >= '0' && text[i] <= '9') {
      value = value * 10 + (text[i] - '0');
      ++digits;
      ++i;
      if (digits > 3) return false;
    }
    if (digits == 0 || value > 255) return false;
    ++parts;
    if (i == text.size()) return parts == 4;
    if (text[i] != '.' || parts == 4) return false;
    ++i;
  }
}

bool SimParams::IsValid(std::string* error) const {
  Checker c("sim", error);
  c.range("control_rate_hz", control_rate_hz, 0.0, true, 100000.0);
  c.non_negative("duration_s", duration_s);
  for (int i = 0; i < 3; ++i) {
    if (c.ok() && !std::isfinite(initial_offset[i])) {
      c.fail("initial_offset[" + std::to_string(i) + "]",
             "must be finite, got " + num_text(initial_offset[i]));
    }
  }
  return c.ok();
}

bool validate(const DaemonParams& d, std::string* error, const std::string& prefix) {
  Checker c(prefix, error);
  c.ipv4("bind_address", d.bind_address);
  c.port("pose_port", d.pose_port);
  c.port("wheel_port", d.wheel_port);
  c.ipv4("command_address", d.command_address);
  c.port("command_port", d.command_port);
  c.distinct_ports("wheel_port", d.wheel_port, "pose_port", d.pose_port);
  if (same_host(d.command_address, d.bind_address)) {
    c.distinct_ports("command_port", d.command_port, "pose_port", d.pose_port);
    c.distinct_ports("command_port", d.command_port, "wheel_port", d.wheel_port);
  }
  check_senders(c, d.allowed_senders);
  c.range("control_rate_hz", d.control_rate_hz, 0.0, true, 10000.0);
  c.range("pose_timeout_s", d.pose_timeout_s, 0.0, true, 60.0);
  c.range("odometry_limit_s", d.odometry_limit_s, 0.0, false, 600.0);
  c.range("wheel_timeout_s", d.wheel_timeout_s, 0.0, true, 60.0);
  c.int_range("max_consecutive_fallbacks", d.max_consecutive_fallbacks, 1, 1000000);
  c.range("recovery_hold_s", d.recovery_hold_s, 0.0, false, 600.0);
  c.positive("decel_rad_s2", d.decel_rad_s2);
  c.range("sequence_restart_timeout_s", d.sequence_restart_timeout_s, 0.0, true, 3600.0);
  c.range("min_pose_quality", d.min_pose_quality, 0.0, false, 1.0);
  check(c, d.limits);
  check(c, d.realtime);
  check(c, d.status);
  c.int_range("histogram_max_us", d.histogram_max_us, 1000, 10000000);
  if (c.ok() && d.control_rate_hz > 0 && d.wheel_timeout_s < 1.0 / d.control_rate_hz) {
    c.fail("wheel_timeout_s", "must be >= one control period (" +
                                  num_text(1.0 / d.control_rate_hz) + " s), got " +
                                  num_text(d.wheel_timeout_s));
  }
  return c.ok();
}

bool validate(const SimProcessParams& s, std::string* error, const std::string& prefix) {
  Checker c(prefix, error);
  c.ipv4("bind_address", s.bind_address);
  c.port("command_port", s.command_port);
  c.ipv4("pose_address", s.pose_address);
  c.port("pose_port", s.pose_port);
  c.ipv4("wheel_address", s.wheel_address);
  c.port("wheel_port", s.wheel_port);
  if (same_host(s.pose_address, s.wheel_address)) {
    c.distinct_ports("wheel_port", s.wheel_port, "pose_port", s.pose_port);
  }
  if (same_host(s.bind_address, s.pose_address)) {
    c.distinct_ports("command_port", s.command_port, "pose_port", s.pose_port);
  }
  if (same_host(s.bind_address, s.wheel_address)) {
    c.distinct_ports("command_port", s.command_port, "wheel_port", s.wheel_port);
  }
  check_senders(c, s.allowed_senders);
  c.range("wheel_rate_hz", s.wheel_rate_hz, 0.0, true, 100000.0);
  c.range("command_timeout_s", s.command_timeout_s, 0.0, true, 60.0);
  c.positive("brake_decel_rad_s2", s.brake_decel_rad_s2);
  c.non_negative("duration_s", s.duration_s);
  c.range("sequence_restart_timeout_s", s.sequence_restart_timeout_s, 0.0, true, 3600.0);
  check(c, s.limits);
  check(c, s.realtime);
  check(c, s.status);
  return c.ok();
}

namespace {

bool validate_trajectory(const TrajectoryConfig& t, std::string* error) {
  Checker c("trajectory", error);
  if (t.name.empty()) c.fail("name", "must be circle, lemniscate, multi-lemniscate or a file path");
  c.positive("circle.diameter_m", t.circle.diameter_m);
  c.positive("circle.speed_mps", t.circle.speed_mps);
  c.positive("circle.laps", t.circle.laps);
  for (int i = 0; i < 2; ++i) {
    if (c.ok() && !std::isfinite(t.circle.center_m[i])) {
      c.fail("circle.center_m[" + std::to_string(i) + "]",
             "must be finite, got " + num_text(t.circle.center_m[i]));
    }
  }
  c.non_negative("circle.ramp_s", t.circle.ramp_s);
  c.positive("lemniscate.half_length_m", t.lemniscate.half_length_m);
  c.positive("lemniscate.half_width_m", t.lemniscate.half_width_m);
  c.positive("lemniscate.period_s", t.lemniscate.period_s);
  c.int_range("lemniscate.laps", t.lemniscate.laps, 1, 1000000);
  c.non_negative("lemniscate.ramp_s", t.lemniscate.ramp_s);
  c.int_range("multi_laps", t.multi_laps, 1, 1000000);
  return c.ok();
}

}  // namespace

bool validate(const SkidConfig& config, std::string* error) {
  std::string m;
  bool ok = config.platform.IsValid(&m);  // (evaluated before m is passed on)
  if (!owner_valid(ok, "platform", m, error)) return false;
  ok = config.ocp.IsValid(&m);
  if (!owner_valid(ok, "ocp", m, error)) return false;
  ok = config.solver.IsValid(&m);
  if (!owner_valid(ok, "solver", m, error)) return false;
  ok = config.estimator.IsValid(&m);
  if (!owner_valid(ok, "estimator", m, error)) return false;
  ok = config.plant.IsValid(&m);
  if (!owner_valid(ok, "plant", m, error)) return false;
  if (!config.sim.IsValid(error)) return false;
  if (!validate_trajectory(config.trajectory, error)) return false;
  if (!validate(config.daemon, error, "daemon")) return false;
  if (!validate(config.simulator, error, "simulator")) return false;

  // Cross-checks between sections.
  Checker c("", error);
  const double latency_s = config.plant.vslam_latency_s;
  if (!(config.estimator.history_s > latency_s)) {
    c.fail("estimator.history_s", "must be > plant.vslam_latency_s (" + num_text(latency_s) +
                                      " s) to compensate the latency, got " +
                                      num_text(config.estimator.history_s));
  }
  const double stage_dt_s = config.ocp.stage_dt_s;
  if (c.ok() && !(1.0 / config.daemon.control_rate_hz < stage_dt_s)) {
    c.fail("daemon.control_rate_hz", "must be > 1 / ocp.stage_dt_s (" + num_text(1.0 / stage_dt_s) +
                                         " Hz), got " + num_text(config.daemon.control_rate_hz));
  }
  if (c.ok() && !(1.0 / config.sim.control_rate_hz < stage_dt_s)) {
    c.fail("sim.control_rate_hz", "must be > 1 / ocp.stage_dt_s (" + num_text(1.0 / stage_dt_s) +
                                      " Hz), got " + num_text(config.sim.control_rate_hz));
  }
  if (c.ok() && !(config.sim.control_rate_hz <= config.plant.loop_rate_hz)) {
    // skid-eval's controller cannot see new data faster than the simulated low-level loop.
    c.fail("sim.control_rate_hz", "must be <= plant.loop_rate_hz (" +
                                      num_text(config.plant.loop_rate_hz) + " Hz), got " +
                                      num_text(config.sim.control_rate_hz));
  }
  const double vslam_period_s = 1.0 / config.plant.vslam_rate_hz;
  if (c.ok() && !(config.daemon.pose_timeout_s > vslam_period_s)) {
    c.fail("daemon.pose_timeout_s", "must be > one VSLAM period 1 / plant.vslam_rate_hz (" +
                                        num_text(vslam_period_s) + " s), got " +
                                        num_text(config.daemon.pose_timeout_s));
  }
  const double du_bound = std::min(-config.ocp.du_min.maxCoeff(), config.ocp.du_max.minCoeff());
  if (c.ok() && !(config.daemon.decel_rad_s2 <= du_bound)) {
    c.fail("daemon.decel_rad_s2", "must be <= the smallest ocp.du bound magnitude (" +
                                      num_text(du_bound) + "), got " +
                                      num_text(config.daemon.decel_rad_s2));
  }
  return c.ok();
}

namespace {

// YAML text -> document; false and *error (with line and column) on a syntax error.
bool parse_yaml(const std::string& yaml_text, YAML::Node* root, std::string* error) {
  try {
    *root = YAML::Load(yaml_text);
    return true;
  } catch (const YAML::Exception& e) {
    if (error) {
      *error = "YAML syntax error at line " + std::to_string(e.mark.line + 1) + ", column " +
               std::to_string(e.mark.column + 1) + ": " + e.msg;
    }
    return false;
  }
}

bool is_builtin_trajectory(const std::string& name) {
  return name == "circle" || name == "lemniscate" || name == "multi-lemniscate";
}

// True when the parsed document itself sets trajectory.name (not merely an earlier overlay).
bool sets_trajectory_name(const YAML::Node& root) {
  if (!root.IsDefined() || !root.IsMap()) return false;
  const YAML::Node t = root["trajectory"];
  if (!t.IsDefined() || !t.IsMap()) return false;
  const YAML::Node n = t["name"];
  return n.IsDefined() && n.IsScalar();
}

// Overlays the document on *config, all or nothing. With `base_dir` (the config file's folder),
// a relative trajectory.name that the document sets and that is no built-in name is stored
// resolved against base_dir.
bool apply_document(const YAML::Node& root, SkidConfig* config, std::string* error,
                    const std::filesystem::path* base_dir) {
  try {
    SkidConfig next = *config;  // all or nothing: *config changes only when everything is valid
    if (!read_document(root, &next, error)) return false;
    std::string& name = next.trajectory.name;
    if (base_dir && sets_trajectory_name(root) && !name.empty() && !is_builtin_trajectory(name)) {
      const std::filesystem::path p(name);
      // Joined, not normalised: "a/../b" must keep its meaning when a is a symlink.
      if (p.is_relative()) name = (*base_dir / p).string();
    }
    *config = std::move(next);
    return true;
  } catch (const YAML::Exception& e) {  // not expected: every read is checked; never crash
    if (error) *error = std::string("config: ") + e.what();
    return false;
  }
}

}  // namespace

bool apply_config_yaml(const std::string& yaml_text, SkidConfig* config, std::string* error) {
  YAML::Node root;
  if (!parse_yaml(yaml_text, &root, error)) return false;
  return apply_document(root, config, error, nullptr);
}

bool apply_config_file(const std::string& path, SkidConfig* config, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (error) *error = path + ": cannot open the config file";
    return false;
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    if (error) *error = path + ": cannot read the config file";
    return false;
  }
  std::string e;
  YAML::Node root;
  const std::filesystem::path base_dir = std::filesystem::path(path).parent_path();
  if (parse_yaml(text.str(), &root, &e) && apply_document(root, config, &e, &base_dir)) {
    return true;
  }
  if (error) *error = path + ": " + e;
  return false;
}

std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& t, std::string* error) {
  std::string e;
  if (!validate_trajectory(t, &e)) {
    if (error) *error = e;
    return nullptr;
  }
  if (t.name == "circle") return make_circle(t.circle);
  if (t.name == "lemniscate") return make_lemniscate(t.lemniscate);
  if (t.name == "multi-lemniscate") {
    LemniscateParams p = t.lemniscate;
    p.laps = t.multi_laps;
    return make_lemniscate(p);
  }
  return load_trajectory_file(t.name, error);
}

}  // namespace skid
