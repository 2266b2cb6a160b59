// YAML -> SkidConfig: overlay, type checks and validation with errors that name the key. The
// applications' own sections (daemon, simulator) are read by src/app_config/app_config.cpp.
#include "skid/config.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "config/config_section.hpp"
#include "skid/check.hpp"
#include "skid/names.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace config_yaml {

// The keys are the params structs' own (their for_each_field); FieldReader reads them.
void read(Section& s, SkidConfig* c) {
  FieldReader r(&s);
  c->for_each_field(r);
}

}  // namespace config_yaml

namespace {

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

bool validate_all(const SkidConfig& config, const ConfigExtension* extension,
                  std::string* error) {
  return validate(config, error) && (!extension || extension->validate(config, error));
}

// True when the parsed document itself sets section.key (not merely an earlier overlay).
bool sets_key(const YAML::Node& root, const char* section, const char* key) {
  if (!root.IsDefined() || !root.IsMap()) return false;
  const YAML::Node t = root[section];
  if (!t.IsDefined() || !t.IsMap()) return false;
  const YAML::Node n = t[key];
  return n.IsDefined() && n.IsScalar();
}

// Reads the document over *config and validates the result. With `base_dir` (the config file's
// folder), a relative trajectory.name that the document sets and that is no built-in name, and a
// relative plant.vslam_error_file it sets, are resolved against base_dir first (validation reads
// the error file).
bool read_document(const YAML::Node& root, SkidConfig* config, ConfigExtension* extension,
                   std::string* error, const std::filesystem::path* base_dir) {
  if (!root.IsDefined() || root.IsNull()) return validate_all(*config, extension, error);
  if (!root.IsMap()) {
    if (error) *error = "config: expected a mapping of sections (platform, ocp, ...) at the top";
    return false;
  }
  config_yaml::Section s(root, "", error);
  read(s, config);
  if (extension) extension->read(s);
  s.finish();
  if (!s.ok()) return false;
  // Joined, not normalised: "a/../b" must keep its meaning when a is a symlink.
  auto resolve = [&](std::string* path) {
    const std::filesystem::path p(*path);
    if (p.is_relative()) *path = (*base_dir / p).string();
  };
  std::string& name = config->trajectory.name;
  if (base_dir && sets_key(root, "trajectory", "name") && !name.empty() &&
      !find_trajectory_type(name)) {
    resolve(&name);
  }
  std::string& error_file = config->plant.vslam_error_file;
  if (base_dir && sets_key(root, "plant", "vslam_error_file") && !error_file.empty()) {
    resolve(&error_file);
  }
  return validate_all(*config, extension, error);
}

}  // namespace

ConfigEntries config_entries(const SkidConfig& config, ConfigExtension* extension) {
  SkidConfig copy = config;  // the readers take pointers; in dump mode they only read them
  ConfigEntries out;
  config_yaml::Section s("", &out);
  config_yaml::read(s, &copy);
  if (extension) extension->read(s);
  return out;
}

namespace {
// A YAML mapping in insertion order: one entry per key, a section holds its children.
struct YamlNode {
  std::string value;
  std::vector<std::pair<std::string, YamlNode>> children;
  YamlNode& child(const std::string& key) {
    for (auto& kv : children)
      if (kv.first == key) return kv.second;
    children.emplace_back(key, YamlNode{});
    return children.back().second;
  }
  void write(std::string* out, int indent) const {
    for (const auto& [key, node] : children) {
      *out += std::string(static_cast<std::size_t>(indent), ' ') + key + ":";
      if (node.children.empty()) {
        *out += " " + node.value + "\n";
      } else {
        *out += "\n";
        node.write(out, indent + 2);
      }
    }
  }
};
}  // namespace

std::string config_yaml_text(const ConfigEntries& entries) {
  YamlNode root;
  for (const auto& [key, value] : entries) {
    YamlNode* n = &root;
    std::size_t from = 0;
    for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', from)) {
      n = &n->child(key.substr(from, dot - from));
      from = dot + 1;
    }
    n->child(key.substr(from)).value = value;
  }
  std::string out;
  root.write(&out, 0);
  return out;
}

bool SimParams::IsValid(std::string* error) const {
  Check c("sim", error);
  c.range("control_rate_hz", control_rate_hz, 0.0, 100000.0, /*lo_open=*/true);
  c.non_negative("duration_s", duration_s);
  c.each_finite("initial_offset", initial_offset);
  return c.ok();
}

bool validate(const SkidConfig& config, std::string* error) {
  std::string m;
  bool ok = config.platform.IsValid(&m);  // (evaluated before m is passed on)
  if (!owner_valid(ok, "platform", m, error)) return false;
  ok = config.ocp.IsValid(&m);
  if (!owner_valid(ok, "ocp", m, error)) return false;
  {
    // Stored with the OCP's bounds (OcpParams::Drive), named in its own section; pi never waits.
    Check d("drive", error);
    if (!d.range("align_heading_rad", config.ocp.align_heading_rad, 0.0, M_PI, true)) return false;
  }
  ok = config.solver.IsValid(&m);
  if (!owner_valid(ok, "solver", m, error)) return false;
  ok = config.estimator.IsValid(&m);
  if (!owner_valid(ok, "estimator", m, error)) return false;
  ok = config.plant.IsValid(&m);
  if (!owner_valid(ok, "plant", m, error)) return false;
  if (!config.sim.IsValid(error)) return false;
  if (!config.trajectory.IsValid(error)) return false;
  if (!config.plant.vslam_error_file.empty()) {
    // Read here so that a missing file or a bad row is a configuration error naming the key, not
    // a failure when the plant starts.
    VslamErrorSeries series;
    if (!read_vslam_error_file(config.plant.vslam_error_file, &series, &m)) {
      if (error) *error = "plant.vslam_error_file: " + m;
      return false;
    }
  }

  // Cross-checks between sections.
  Check c("", error);
  const double latency_s = config.plant.vslam_latency_s;
  c.require("estimator.history_s", config.estimator.history_s > latency_s,
            "> plant.vslam_latency_s (" + number_text(latency_s) +
                " s) to compensate the latency",
            config.estimator.history_s);
  const double stage_rate_hz = 1.0 / config.ocp.stage_dt_s;
  c.require("sim.control_rate_hz", 1.0 / config.sim.control_rate_hz < config.ocp.stage_dt_s,
            "> 1 / ocp.stage_dt_s (" + number_text(stage_rate_hz) + " Hz)",
            config.sim.control_rate_hz);
  // skid-eval's controller cannot see new data faster than the simulated low-level loop.
  c.require("sim.control_rate_hz", config.sim.control_rate_hz <= config.plant.loop_rate_hz,
            "<= plant.loop_rate_hz (" + number_text(config.plant.loop_rate_hz) + " Hz)",
            config.sim.control_rate_hz);
  return c.ok();
}

namespace {

// Documents in the text: a "---" line after content starts another one (one linear pass;
// yaml-cpp's LoadAll grew without bound on some mutated inputs).
int count_documents(const std::string& text) {
  int docs = 0;
  bool content = false;  // the current document has content
  std::size_t i = 0;
  while (i < text.size()) {
    std::size_t end = text.find('\n', i);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(i, end - i);
    const bool marker = line.rfind("---", 0) == 0 &&
                        (line.size() == 3 || line[3] == ' ' || line[3] == '\t' || line[3] == '\r');
    const std::size_t first = line.find_first_not_of(" \t\r");
    const bool blank = first == std::string::npos || line[first] == '#';
    if (marker) {
      if (content || docs == 0) ++docs;
      content = line.find_first_not_of(" \t\r", 3) != std::string::npos;
    } else if (!blank && line.rfind("...", 0) != 0) {
      if (docs == 0) docs = 1;
      content = true;
    }
    i = end + 1;
  }
  return docs;
}

// YAML text -> document; false and *error (with line and column) on a syntax error.
bool parse_yaml(const std::string& yaml_text, YAML::Node* root, std::string* error) {
  try {
    // One document: a second one ("---") would be silently ignored by YAML::Load.
    const int docs = count_documents(yaml_text);
    if (docs > 1) {
      if (error) {
        *error = "config: must be one YAML document, got " + std::to_string(docs) +
                 " (separated by ---)";
      }
      return false;
    }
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

// Overlays the document on *config, all or nothing; `base_dir` as for read_document.
bool apply_document(const YAML::Node& root, SkidConfig* config, ConfigExtension* extension,
                    std::string* error, const std::filesystem::path* base_dir) {
  try {
    SkidConfig next = *config;  // all or nothing: *config changes only when everything is valid
    if (!read_document(root, &next, extension, error, base_dir)) return false;
    *config = std::move(next);
    return true;
  } catch (const YAML::Exception& e) {  // not expected: every read is checked; never crash
    if (error) *error = std::string("config: ") + e.what();
    return false;
  }
}

}  // namespace

bool apply_config_yaml(const std::string& yaml_text, SkidConfig* config, std::string* error,
                       ConfigExtension* extension) {
  YAML::Node root;
  if (!parse_yaml(yaml_text, &root, error)) return false;
  return apply_document(root, config, extension, error, nullptr);
}

bool apply_config_file(const std::string& path, SkidConfig* config, std::string* error,
                       ConfigExtension* extension) {
  // Only a regular file of bounded size (a FIFO or /dev/zero is refused unread).
  std::string text;
  if (read_text_file(path, kMaxConfigFileBytes, &text, error) != TextFileError::kNone) {
    return false;
  }
  std::string e;
  YAML::Node root;
  const std::filesystem::path base_dir = std::filesystem::path(path).parent_path();
  if (parse_yaml(text, &root, &e) && apply_document(root, config, extension, &e, &base_dir)) {
    return true;
  }
  if (error) *error = path + ": " + e;
  return false;
}

}  // namespace skid
