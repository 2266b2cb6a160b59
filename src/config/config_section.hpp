// Private to the config readers (src/config/config.cpp, src/app_config/app_config.cpp): one YAML
// mapping
// bound to one struct, with type checks, unknown-key detection and errors that name the key.
#pragma once
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "skid/enum_names.hpp"
#include "skid/text_file.hpp"

namespace skid {
namespace config_yaml {

// Levenshtein distance, for "did you mean" hints on unknown keys.
inline std::size_t edit_distance(const std::string& a, const std::string& b) {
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

// Text of a scalar for error messages, non-printable bytes escaped (a config of binary garbage
// must not write raw bytes to a terminal or the journal).
inline std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "an empty value";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "'" + printable_text(n.Scalar()) + "'";
}

// A value as YAML text, for the configuration's listing (Section's dump mode).
inline std::string yaml_number(double v) {
  if (std::isnan(v)) return ".nan";
  if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
inline std::string yaml_text(const std::string& t) {
  std::string out = "'";
  for (char ch : t) out += ch == '\'' ? std::string("''") : std::string(1, ch);
  return out + "'";
}

// Every key with its value as YAML text, in the readers' order (sections contiguous).
using Entries = std::vector<std::pair<std::string, std::string>>;

// One YAML mapping bound to one struct. Each field reader records the key as known; finish()
// reports the first key that no reader asked for. The first error sticks: later calls do nothing.
// In dump mode (the second constructor) the readers read nothing: each one appends its key and
// the field's current value to the entries, so the one list of readers also lists the
// configuration (--print-config, a reload's comparison).
class Section {
 public:
  Section(const YAML::Node& node, std::string path, std::string* error)
      : node_(node), path_(std::move(path)), error_(error) {
    if (node_.IsDefined() && !node_.IsNull() && !node_.IsMap()) {
      fail(path_ + ": expected a mapping of keys, got " + describe(node_));
    }
  }
  Section(std::string path, Entries* dump) : path_(std::move(path)), error_(nullptr), dump_(dump) {}

  bool ok() const { return ok_; }

  void number(const char* key, double* out) {
    if (dump_) return put(key, yaml_number(*out));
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
    if (dump_) return put(key, std::to_string(*out));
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
    if (dump_) return put(key, std::to_string(*out));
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
    if (dump_) return put(key, *out ? "true" : "false");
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
    if (dump_) return put(key, yaml_text(*out));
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
    if (dump_) {
      std::string v = "[";
      for (int i = 0; i < N; ++i) v += (i ? ", " : "") + yaml_number((*out)[i]);
      return put(key, v + "]");
    }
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
    if (dump_) {
      std::string v = "[";
      for (std::size_t i = 0; i < out->size(); ++i) v += (i ? ", " : "") + yaml_text((*out)[i]);
      return put(key, v + "]");
    }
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
    if (dump_) {
      std::string v = "{";
      for (const auto& kv : *out) v += (v.size() > 1 ? ", " : "") + yaml_text(kv.first) + ": " + yaml_text(kv.second);
      return put(key, v + "}");
    }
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

  // An enum by the names of its table (skid/enum_names.hpp).
  template <typename E>
  void enumeration(const char* key, E* out) {
    if (dump_) return put(key, enum_name(*out));
    YAML::Node n;
    if (!take(key, &n)) return;
    if (scalar(n) && parse_enum(n.Scalar(), out)) return;
    fail(name(key) + ": expected one of " + enum_names_list<E>() + ", got " + describe(n));
  }

  // A nested mapping (a missing one is empty: everything keeps its value).
  Section sub(const char* key) {
    if (dump_) return Section(name(key), dump_);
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
    if (dump_ || !ok_ || !node_.IsMap()) return;
    std::set<std::string> seen;
    for (const auto& kv : node_) {
      if (!scalar(kv.first)) {  // "? [a, b]: 1": no name to match or to print
        fail((path_.empty() ? std::string("config") : path_) + ": keys must be text, got " +
             describe(kv.first) + " as a key");
        return;
      }
      const std::string k = printable_text(kv.first.Scalar());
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

  void put(const char* key, std::string value) { dump_->emplace_back(name(key), std::move(value)); }

  void fail(const std::string& m) {
    if (ok_ && error_) *error_ = m;
    ok_ = false;
  }

  YAML::Node node_;
  std::string path_;
  std::string* error_;
  bool ok_ = true;
  std::set<std::string> known_;
  Entries* dump_ = nullptr;
};

// Reads (or, on a dump Section, lists) the fields a struct names in its for_each_field: every
// params struct lists its YAML keys there, f(key, &field), and a field that is itself such a
// struct is a nested section. This walk is the one list of keys: reading, unknown-key errors
// (Section::finish), the listing (config_entries, --print-config) and the tests' key table.
class FieldReader {
 public:
  explicit FieldReader(Section* s) : s_(s) {}
  void operator()(const char* key, double* p) { s_->number(key, p); }
  void operator()(const char* key, int* p) { s_->integer(key, p); }
  void operator()(const char* key, std::uint64_t* p) { s_->unsigned64(key, p); }
  void operator()(const char* key, bool* p) { s_->boolean(key, p); }
  void operator()(const char* key, std::string* p) { s_->text(key, p); }
  void operator()(const char* key, std::vector<std::string>* p) { s_->text_list(key, p); }
  void operator()(const char* key, std::map<std::string, std::string>* p) { s_->text_map(key, p); }
  template <typename E, typename = std::enable_if_t<std::is_enum_v<E>>>
  void operator()(const char* key, E* p) {
    s_->enumeration(key, p);
  }
  template <int N>
  void operator()(const char* key, Eigen::Matrix<double, N, 1>* p) {
    s_->vector(key, p);
  }
  template <typename T>
  auto operator()(const char* key, T* p) -> decltype(p->for_each_field(*this), void()) {
    Section sub = s_->sub(key);
    FieldReader r(&sub);
    p->for_each_field(r);
    sub.finish();
    s_->merge(sub);
  }

 private:
  Section* s_;
};

}  // namespace config_yaml
}  // namespace skid
