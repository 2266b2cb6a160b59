// Random test cases with fixed seeds: every run of a test draws the same numbers, so a bound
// measured over "N seeds" in one run holds the same way in the next.
#pragma once
#include <cstdint>
#include <random>

namespace skid::test {

// The seeds a test sweeps: 1 .. n (0 is avoided: some engines treat it specially).
inline std::uint32_t seed(int i) { return static_cast<std::uint32_t>(i + 1); }

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen_); }
  double normal(double sigma) { return std::normal_distribution<double>(0.0, sigma)(gen_); }
  int integer(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(gen_); }
  std::mt19937& engine() { return gen_; }

 private:
  std::mt19937 gen_;
};

}  // namespace skid::test
