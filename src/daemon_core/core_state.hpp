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

// What a DECEL ends in when nothing latches a stop meanwhile (docs/daemon.md, "Modes").
enum class DecelEnd {
  kStop,      // at rest: STOP (pose lost, failed solves, a failed splice)
  kFinished,  // at rest: FINISHED (the trajectory's end)
  kRun,       // back to RUN once the wheel speeds are current again (late wheel speeds)
};

// A stop that holds the platform until the operator (Resume, Start) or a new run releases it
// (docs/operator.md, "Lifecycle"; docs/safety.md, "Off-path guard"): a DECEL with one ends in
// STOP, and WAIT_DATA / STOP do not start. Its name is the mode change's reason and the hold's.
enum class Latch { kNone, kPaused, kAborted, kPreempted, kOffPath };
template <>
struct EnumNames<Latch> {
  static constexpr EnumName<Latch> kTable[] = {{Latch::kNone, ""},
                                               {Latch::kPaused, "paused"},
                                               {Latch::kAborted, "aborted"},
                                               {Latch::kPreempted, "preempted"},
                                               {Latch::kOffPath, "off_path"}};
};
const char* to_string(Latch l);

// The core's mode: the state and the data that belong to it, set together by one transition
// (DaemonCore::set_state), so a DECEL is never entered without what it ends in. Plain data: no
// allocation, copied by value in the cycle.
struct Mode {
  State state = State::kWaitData;
  const char* reason = "";  // static: why it was entered (the mode change's reason)
  DecelEnd decel_end = DecelEnd::kStop;  // DECEL
  Latch latch = Latch::kNone;            // WAIT_DATA, DECEL, STOP; none in RUN and FINISHED

  static Mode wait_data(const char* why) { return {State::kWaitData, why}; }
  static Mode run(const char* why) { return {State::kRun, why}; }
  static Mode decel(const char* why, DecelEnd end, Latch latch = Latch::kNone) {
    return {State::kDecel, why, end, latch};
  }
  static Mode stop(const char* why, Latch latch) {
    return {State::kStop, why, DecelEnd::kStop, latch};
  }
  static Mode finished(const char* why) { return {State::kFinished, why}; }
};

}  // namespace skid
