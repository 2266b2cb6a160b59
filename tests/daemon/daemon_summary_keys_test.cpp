// docs/daemon.md, "Summary": its key table against the summary the daemon writes. The table's
// rows are the summary's top-level keys, in the order to_json(DaemonSummary) writes them; the
// second column gives an object's fields (`{a, b {c, d}}`) or an array of objects' fields
// (`[{a, b}]`), and a field given without fields of its own is not looked into. The summary is
// built with every optional part present (async mode, an off-path mode change, a gate hold, a
// mission's end, a floor release), so that every key it can write is compared.
#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "skid-nmpcd/daemon_summary.hpp"

namespace skid {
namespace {

// The fields the doc gives for one key: none (a leaf), an object's or an array of objects'.
struct Spec {
  enum Kind { kLeaf, kObject, kArrayOfObjects } kind = kLeaf;
  std::vector<std::pair<std::string, Spec>> fields;  // in the doc's order
};

// Parses `{a, b {c}, d [{e, f}]}` and `[{...}]`; anything else in the cell is a parse error.
class SpecParser {
 public:
  explicit SpecParser(const std::string& text) : s_(text) {}
  bool parse(Spec* out, std::string* error) {
    skip();
    if (pos_ == s_.size()) return true;  // an empty cell: a leaf
    if (!value(out)) {
      *error = "cannot read the fields at character " + std::to_string(pos_) + " of '" + s_ + "'";
      return false;
    }
    skip();
    if (pos_ != s_.size()) {
      *error = "text after the fields in '" + s_ + "'";
      return false;
    }
    return true;
  }

 private:
  void skip() {
    while (pos_ < s_.size() && s_[pos_] == ' ') ++pos_;
  }
  bool eat(char c) {
    skip();
    if (pos_ < s_.size() && s_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool value(Spec* out) {
    if (eat('[')) {
      out->kind = Spec::kArrayOfObjects;
      return object(out) && eat(']');
    }
    out->kind = Spec::kObject;
    return object(out);
  }
  bool object(Spec* out) {
    if (!eat('{')) return false;
    do {
      skip();
      std::string name;
      while (pos_ < s_.size() && (std::islower(static_cast<unsigned char>(s_[pos_])) ||
                                  std::isdigit(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_'))
        name += s_[pos_++];
      if (name.empty()) return false;
      Spec field;
      skip();
      if (pos_ < s_.size() && (s_[pos_] == '{' || s_[pos_] == '[') && !value(&field)) return false;
      out->fields.emplace_back(name, field);
    } while (eat(','));
    return eat('}');
  }

  const std::string& s_;
  size_t pos_ = 0;
};

// The rows of the key table in docs/daemon.md's "Summary" section, as one object.
Spec documented_summary(std::vector<std::string>* errors) {
  Spec top;
  top.kind = Spec::kObject;
  std::ifstream in(std::string(SKID_SOURCE_DIR) + "/docs/daemon.md");
  if (!in) {
    errors->push_back("docs/daemon.md cannot be read");
    return top;
  }
  std::string line;
  bool in_section = false;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.rfind("## ", 0) == 0) in_section = line.rfind("## Summary (`--summary-json`)", 0) == 0;
    if (!in_section || line.rfind("| `", 0) != 0) continue;
    // | `key` | `fields` or empty | what |
    std::vector<std::string> cells;
    std::stringstream row(line.substr(1));
    std::string cell;
    while (std::getline(row, cell, '|')) cells.push_back(cell);
    const auto unquote = [](std::string c) {
      const size_t a = c.find('`'), b = c.rfind('`');
      return a == std::string::npos || b == a ? std::string() : c.substr(a + 1, b - a - 1);
    };
    const std::string key = cells.empty() ? "" : unquote(cells[0]);
    if (cells.size() < 3 || key.empty()) {
      errors->push_back("docs/daemon.md:" + std::to_string(n) + ": not a `key` | fields | what row");
      continue;
    }
    Spec spec;
    std::string error;
    if (!SpecParser(unquote(cells[1])).parse(&spec, &error))
      errors->push_back("docs/daemon.md:" + std::to_string(n) + ": " + error);
    top.fields.emplace_back(key, spec);
  }
  if (top.fields.empty()) errors->push_back("docs/daemon.md: no key table in \"Summary\"");
  return top;
}

// Every difference between the documented fields and the JSON at `path`.
void compare(const Spec& doc, const Json& j, const std::string& path, std::vector<std::string>* errors) {
  if (doc.kind == Spec::kLeaf) return;
  if (doc.kind == Spec::kArrayOfObjects) {
    if (!j.is_array() || j.empty()) {
      errors->push_back(path + ": documented as an array of objects, the summary has " + j.dump());
      return;
    }
    Json merged = Json::object();  // the union of the elements' keys (some are optional)
    for (const Json& e : j) {
      if (!e.is_object()) {
        errors->push_back(path + ": an element is not an object");
        return;
      }
      for (const auto& [k, v] : e.items()) merged[k] = v;
    }
    Spec object = doc;
    object.kind = Spec::kObject;
    compare(object, merged, path + "[]", errors);
    return;
  }
  if (!j.is_object()) {
    errors->push_back(path + ": documented as an object, the summary has " + j.dump());
    return;
  }
  std::vector<std::string> doc_keys, json_keys;
  std::set<std::string> seen;
  for (const auto& [name, field] : doc.fields) {
    doc_keys.push_back(name);
    if (!seen.insert(name).second) errors->push_back(path + "." + name + ": documented twice");
    if (!j.contains(name))
      errors->push_back(path + "." + name + ": documented, not in the summary");
    else
      compare(field, j[name], path + "." + name, errors);
  }
  for (const auto& [name, value] : j.items()) {
    json_keys.push_back(name);
    if (!seen.count(name)) errors->push_back(path + "." + name + ": in the summary, not documented");
  }
  if (errors->empty() && doc_keys != json_keys) {
    std::string d, s;
    for (const std::string& k : doc_keys) d += " " + k;
    for (const std::string& k : json_keys) s += " " + k;
    errors->push_back(path + ": the documented order is" + d + "; the summary's is" + s);
  }
}

// A summary with every optional part present.
DaemonSummary full_summary() {
  DaemonSummary s;
  s.has_async = true;
  s.floor_releases.push_back({10.0, 12.0});
  s.floor_releases.push_back({20.0, std::numeric_limits<double>::infinity()});
  s.gate.holds.emplace_back();
  s.mode_changes.emplace_back();  // an ordinary change: no path errors
  s.mode_changes.emplace_back();
  s.mode_changes.back().path_error_m = 0.6;  // an off_path DECEL
  s.mode_changes.back().path_heading_error_rad = 0.1;
  s.missions.emplace_back();
  return s;
}

TEST(DaemonSummaryKeys, TheDocumentedKeysAreTheSummarys) {
  std::vector<std::string> errors;
  const Spec doc = documented_summary(&errors);
  ASSERT_TRUE(errors.empty()) << errors.front();
  compare(doc, to_json(full_summary()), "summary", &errors);
  std::string all;
  for (const std::string& e : errors) all += "\n  " + e;
  EXPECT_TRUE(errors.empty()) << "docs/daemon.md, \"Summary\", against to_json(DaemonSummary):" << all;
}

// The comparison finds a missing, an extra and a misplaced key, nested ones too.
TEST(DaemonSummaryKeys, TheComparisonSeesEachKindOfDifference) {
  Spec spec;
  std::string error;
  ASSERT_TRUE(SpecParser("{a, b {c, d}, e [{f}]}").parse(&spec, &error)) << error;
  const Json same = Json::parse(R"({"a": 1, "b": {"c": 1, "d": 2}, "e": [{"f": 1}]})");
  std::vector<std::string> errors;
  compare(spec, same, "x", &errors);
  EXPECT_TRUE(errors.empty());
  for (const char* other : {R"({"a": 1, "b": {"c": 1}, "e": [{"f": 1}]})",
                            R"({"a": 1, "b": {"c": 1, "d": 2, "g": 3}, "e": [{"f": 1}]})",
                            R"({"a": 1, "b": {"c": 1, "d": 2}, "e": [{"f": 1, "h": 2}]})",
                            R"({"b": {"c": 1, "d": 2}, "a": 1, "e": [{"f": 1}]})",
                            R"({"a": 1, "b": 2, "e": [{"f": 1}]})"}) {
    errors.clear();
    compare(spec, Json::parse(other), "x", &errors);
    EXPECT_FALSE(errors.empty()) << other;
  }
  EXPECT_FALSE(SpecParser("{a, b").parse(&spec, &error));
  EXPECT_FALSE(SpecParser("a, b").parse(&spec, &error));
}

}  // namespace
}  // namespace skid
