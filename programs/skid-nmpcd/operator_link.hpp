// The hand-over between the operator interface (gRPC threads, programs/skid-nmpcd/operator/) and
// the real-time
// loop (docs/operator.md, "Missions and the loop"): requests go in through a lock-free queue and
// are taken at the start of a cycle; each gets an acknowledgement back; missions the loop lets
// go come back to be freed off the loop; the loop's state comes out as a snapshot in a triple
// buffer. The loop side never blocks, waits or allocates; the interface side has one producer
// at a time (it serialises its own threads).
#pragma once
#include <array>
#include <cstdint>

#include "daemon_core/loop_snapshot.hpp"
#include "daemon_core/mission.hpp"
#include "daemon_core/operator_request.hpp"
#include "skid/triple_buffer.hpp"
#include "runtime/spsc_queue.hpp"

namespace skid {

struct OperatorLink {
  SpscQueue<OperatorRequest, 64> requests;  // interface -> loop
  SpscQueue<OperatorAck, 64> acks;          // loop -> interface
  SpscQueue<Mission*, 64> retired;          // loop -> interface: free these
  TripleBuffer<LoopSnapshot> snapshot;      // loop -> interface
};

}  // namespace skid
