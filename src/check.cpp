#include "skid/check.hpp"

#include <cmath>
#include <cstdio>
#include <utility>

namespace skid {

std::string number_text(double v) {
  // 10 significant digits: short for huge and tiny values, exact enough for config values.
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.10g", v);
  return buf;
}

Check::Check(std::string prefix, std::string* error, Report report)
    : prefix_(std::move(prefix)), error_(error), report_(report) {
  if (error_ != nullptr) error_->clear();
}

std::string Check::key_name(const std::string& key) const {
  return prefix_.empty() ? key : prefix_ + "." + key;
}

std::string Check::indexed(const std::string& key, int i) {
  return key + "[" + std::to_string(i) + "]";
}

bool Check::fail(const std::string& key, const std::string& rule, const std::string& got) {
  if (error_ != nullptr && active()) {
    if (!ok_) *error_ += "; ";
    *error_ += key_name(key) + ": must be " + rule + ", got " + got;
  }
  ok_ = false;
  return false;
}

bool Check::require(const std::string& key, bool good, const std::string& rule, double got) {
  if (!active() || good) return good;
  return fail(key, rule, number_text(got));
}

bool Check::require_int(const std::string& key, bool good, const std::string& rule,
                        long long got) {
  if (!active() || good) return good;
  return fail(key, rule, std::to_string(got));
}

bool Check::require_text(const std::string& key, bool good, const std::string& rule,
                         const std::string& got) {
  if (!active() || good) return good;
  return fail(key, rule, got);
}

bool Check::adopt(bool ok, const std::string& message) {
  if (!active() || ok) return ok;
  if (error_ != nullptr) {
    if (!ok_) *error_ += "; ";
    *error_ += key_name(message);
  }
  ok_ = false;
  return false;
}

bool Check::finite(const std::string& key, double v) {
  return require(key, std::isfinite(v), "finite", v);
}

bool Check::positive(const std::string& key, double v) {
  return require(key, std::isfinite(v) && v > 0.0, "finite and > 0", v);
}

bool Check::non_negative(const std::string& key, double v) {
  return require(key, std::isfinite(v) && v >= 0.0, "finite and >= 0", v);
}

bool Check::range(const std::string& key, double v, double lo, double hi, bool lo_open,
                  bool hi_open) {
  const bool good = (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  return require(key, good,
                 std::string("in ") + (lo_open ? "(" : "[") + number_text(lo) + ", " +
                     number_text(hi) + (hi_open ? ")" : "]"),
                 v);
}

bool Check::int_range(const std::string& key, long long v, long long lo, long long hi) {
  return require_int(key, v >= lo && v <= hi,
                     "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", v);
}

bool Check::at_least(const std::string& key, long long v, long long lo) {
  return require_int(key, v >= lo, ">= " + std::to_string(lo), v);
}

}  // namespace skid
