#include "daemon_core/core_state.hpp"

namespace skid {

const char* to_string(State s) { return enum_name(s); }
const char* to_string(Latch l) { return enum_name(l); }

protocol::CommandMode wire_mode(State s) {
  switch (s) {
    case State::kWaitData: return protocol::CommandMode::kHold;
    case State::kRun:
    case State::kDecel: return protocol::CommandMode::kRun;
    default: return protocol::CommandMode::kStop;
  }
}

}  // namespace skid
