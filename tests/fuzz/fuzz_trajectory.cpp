// libFuzzer target: the trajectory file parser (src/trajectory/trajectory_file.cpp). The input is
// the file;
// a parsed trajectory is sampled over its whole duration (the spline must stay finite and defined).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/memfile.hpp"
#include "skid/trajectory.hpp"
#include "skid/trajectory_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  MemFile file(data, size);
  std::string error;
  const auto traj = skid::load_trajectory_file(file.path(), &error);
  if (!traj) return 0;
  const double T = traj->duration_s();
  if (!(std::isfinite(T) && T > 0.0)) std::abort();  // the parser promised a usable trajectory
  for (int k = 0; k <= 64; ++k) (void)traj->sample(T * k / 64.0);
  return 0;
}
