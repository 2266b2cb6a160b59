// libFuzzer target: the pcap reader of skid-replay (programs/skid-replay/replay.cpp: libpcap, link
// layers,
// IPv4/UDP extraction, then the daemon's intake and core). The input is the capture file; packet
// time is bounded to 50 ms (50 control cycles) so that one input stays cheap.
#include <cstddef>
#include <cstdint>

#include "fuzz/memfile.hpp"
#include "skid-replay/replay.hpp"
#include "app_config/app_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const skid::AppConfig config = [] {
    skid::AppConfig c;
    c.daemon.allowed_senders.clear();  // any sender: reach the decoders
    return c;
  }();
  MemFile file(data, size);
  skid::ReplayOptions options;
  options.max_duration_s = 0.05;
  (void)skid::replay_pcap(file.path(), config, options);
  return 0;
}
