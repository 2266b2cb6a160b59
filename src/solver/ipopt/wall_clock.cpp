// Opt-in for an executable (linked into skid-nmpcd only, never into a library): replaces Ipopt's
// CpuTime() and SysTime() with the monotonic clock.
//
// Ipopt 3.11 times each of its ~30 internal tasks per iteration with Ipopt::CpuTime() and
// Ipopt::SysTime(), i.e. two getrusage() system calls per start and per end (no option turns
// this off before 3.14's timing_statistics): ~120 system calls per real-time call
// (docs/ipopt_profile.md). libipopt calls both through its PLT, so these definitions in the
// executable take their place for the whole process: the monotonic clock (vDSO, ~50 ns) stands
// in for CPU time (max_cpu_time becomes wall time) and system time reads as zero. Ipopt's
// WallclockTime() is left as it is. A process that links this file changes the meaning of
// max_cpu_time for every Ipopt user in it, which is why no library carries it.
#include <IpUtils.hpp>

#include <chrono>

namespace Ipopt {
Number CpuTime() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
Number SysTime() { return 0.0; }
}  // namespace Ipopt
