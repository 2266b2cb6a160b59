// Whether skid-view has the daemon's Watch stream, and since when (docs/view.md, "When the
// daemon is down"): the page's "daemon unreachable since ..." notice and the Foxglove status.
#pragma once
#include <cstdint>
#include <string>

namespace skid::view {

struct LinkState {
  bool connected = false;
  // When the present state began (connected: the first status of this stream; down: the first
  // failure after the last status), Unix time in milliseconds.
  std::int64_t since_unix_ms = 0;
  std::string daemon;  // HOST:PORT
  std::string error;   // why it is down (gRPC's message); empty while connected
};

}  // namespace skid::view
