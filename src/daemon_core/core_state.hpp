// The daemon core's modes and what each sends on the wire (docs/daemon.md, "Modes").
#pragma once
#include "skid/enum_names.hpp"
#include "skid/protocol.hpp"

namespace skid {

// Internal state. On the wire: kWaitData -> HOLD (at rest, waiting for data), kRun and kDecel ->
// RUN (during kDecel the daemon itself ramps the speeds down within the acceleration bound),
// kStop and kFinished -> STOP (speeds 0).
enum class State { kWaitData, kRun, kDecel, kStop, kFinished };
template <>
struct EnumNames<State> {  // logs and JSON summaries
  static constexpr EnumName<State> kTable[] = {{State::kWaitData, "WAIT_DATA"},
                                               {State::kRun, "RUN"},
                                               {State::kDecel, "DECEL"},
                                               {State::kStop, "STOP"},
                                               {State::kFinished, "FINISHED"}};
};
const char* to_string(State s);
protocol::CommandMode wire_mode(State s);

}  // namespace skid
