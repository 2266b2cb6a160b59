// The one wording of a bad parameter: "<prefix>.<key>: must be <rule>, got <value>", numbers as
// %g (1e-09, 1e+308, nan), used by every Params::IsValid and by the config loader. Public because
// the application libraries (daemon, simulator) check their own parameters the same way.
#pragma once
#include <string>

namespace skid {

// %g-style text of a number for messages: "0.05", "1e-09", "1e+308", "inf", "nan".
std::string number_text(double v);

// Collects the first failure (or, with Report::kAll, every failure joined by "; ") into *error;
// error may be null. Each check is skipped once a failure is recorded in kFirst mode, so a chain
// of checks reads like a list of rules and `return c.ok();` ends it.
class Check {
 public:
  enum class Report { kFirst, kAll };
  // prefix: the section in keys ("ocp", "daemon.realtime"); empty for none.
  explicit Check(std::string prefix, std::string* error = nullptr, Report report = Report::kFirst);

  bool ok() const { return ok_; }
  // The full name of key ("ocp.horizon").
  std::string key_name(const std::string& key) const;

  // Generic rules: when !good, "<key>: must be <rule>, got <got>".
  bool require(const std::string& key, bool good, const std::string& rule, double got);
  bool require_int(const std::string& key, bool good, const std::string& rule, long long got);
  // got is used as given (quote text yourself: "'localhost'").
  bool require_text(const std::string& key, bool good, const std::string& rule,
                    const std::string& got);

  // A nested part's own IsValid result: its message (keys relative to this prefix, e.g.
  // "limits.max_abs_position_m: ...") is recorded with this prefix in front.
  bool adopt(bool ok, const std::string& message);

  bool finite(const std::string& key, double v);        // "finite"
  bool positive(const std::string& key, double v);      // "finite and > 0"
  bool non_negative(const std::string& key, double v);  // "finite and >= 0"
  // lo < v (lo_open) or lo <= v; v < hi (hi_open) or v <= hi: "in (lo, hi]" and so on. NaN fails.
  bool range(const std::string& key, double v, double lo, double hi, bool lo_open = false,
             bool hi_open = false);
  bool int_range(const std::string& key, long long v, long long lo, long long hi);  // "in [lo, hi]"
  bool at_least(const std::string& key, long long v, long long lo);                // ">= lo"

  // Per-element checks of a vector (Eigen or anything with size() and operator[]): key[i].
  template <typename V>
  bool each_finite(const std::string& key, const V& v) {
    for (int i = 0; i < static_cast<int>(v.size()); ++i) finite(indexed(key, i), v[i]);
    return ok_;
  }
  template <typename V>
  bool each_non_negative(const std::string& key, const V& v) {
    for (int i = 0; i < static_cast<int>(v.size()); ++i) non_negative(indexed(key, i), v[i]);
    return ok_;
  }
  static std::string indexed(const std::string& key, int i);

 private:
  bool active() const { return ok_ || report_ == Report::kAll; }
  bool fail(const std::string& key, const std::string& rule, const std::string& got);

  std::string prefix_;
  std::string* error_;
  Report report_;
  bool ok_ = true;
};

}  // namespace skid
