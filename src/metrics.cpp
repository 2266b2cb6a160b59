#include "skid/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace skid {

void ErrorStats::add(double e) {
  ++n_;
  sum_ += e;
  sum_sq_ += e * e;
  max_ = std::max(max_, e);
}

double ErrorStats::avg() const { return n_ ? sum_ / static_cast<double>(n_) : 0.0; }
double ErrorStats::rms() const {
  return n_ ? std::sqrt(sum_sq_ / static_cast<double>(n_)) : 0.0;
}

LatencyHistogram::LatencyHistogram(int max_us)
    : bins_(static_cast<size_t>(std::max(1, max_us)) + 1, 0) {}

void LatencyHistogram::add(double us) {
  if (!(us >= 0.0)) us = 0.0;  // NaN or negative: count as zero rather than lose the cycle
  const size_t last = bins_.size() - 1;  // overflow bin
  const size_t i = us >= static_cast<double>(last) ? last : static_cast<size_t>(us);
  ++bins_[i];
  ++n_;
  max_ = std::max(max_, us);
}

double LatencyHistogram::percentile(double q) const {
  if (n_ == 0) return 0.0;
  q = std::clamp(q, 0.0, 1.0);
  // Smallest bin upper edge such that at least q of the samples are at or below it.
  const double target = q * static_cast<double>(n_);
  uint64_t acc = 0;
  for (size_t i = 0; i < bins_.size(); ++i) {
    acc += bins_[i];
    if (static_cast<double>(acc) >= target && acc > 0) {
      if (i == bins_.size() - 1) return max_;
      return std::min(static_cast<double>(i + 1), max_);
    }
  }
  return max_;
}

double LatencyHistogram::share_under(double us) const {
  if (n_ == 0) return 0.0;
  // Bins entirely below `us` (bin i holds [i, i+1)).
  const size_t last = bins_.size() - 1;
  const size_t lim = us <= 0 ? 0 : std::min(static_cast<size_t>(us), last);
  uint64_t acc = 0;
  for (size_t i = 0; i < lim; ++i) acc += bins_[i];
  return static_cast<double>(acc) / static_cast<double>(n_);
}

void LatencyHistogram::reset() {
  std::fill(bins_.begin(), bins_.end(), 0);
  n_ = 0;
  max_ = 0.0;
}

std::string LatencyHistogram::cdf_csv() const {
  std::string out = "t_us,share_faster\n";
  if (n_ == 0) return out;
  uint64_t acc = 0;
  char line[64];
  for (size_t i = 0; i < bins_.size(); ++i) {
    if (bins_[i] == 0) continue;
    acc += bins_[i];
    const double edge = i == bins_.size() - 1 ? max_ : static_cast<double>(i + 1);
    std::snprintf(line, sizeof line, "%.0f,%.9f\n", edge,
                  static_cast<double>(acc) / static_cast<double>(n_));
    out += line;
  }
  return out;
}

}  // namespace skid
