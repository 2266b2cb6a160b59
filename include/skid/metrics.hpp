// Tracking errors and latency statistics (preallocated, no allocation when recording).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace skid {

// Running average / RMS / max of a non-negative error.
class ErrorStats {
 public:
  void add(double e);
  long count() const { return n_; }
  double avg() const;
  double rms() const;
  double max() const { return max_; }
 private:
  long n_ = 0;
  double sum_ = 0.0, sum_sq_ = 0.0, max_ = 0.0;
};

// Cycle-time histogram with 1 us bins up to max_us (larger values land in an overflow bin,
// their maximum kept exactly).
class LatencyHistogram {
 public:
  explicit LatencyHistogram(int max_us = 100000);
  void add(double us);
  long count() const { return n_; }
  double percentile(double q) const;  // q in [0, 1], bin resolution
  double median() const { return percentile(0.5); }
  double max_us() const { return max_; }
  double share_under(double us) const;
  void reset();
  // "t_us,share_faster" rows for the paper's "share of cycles faster than t" plot.
  std::string cdf_csv() const;
 private:
  std::vector<uint64_t> bins_;
  long n_ = 0;
  double max_ = 0.0;
};

}  // namespace skid
