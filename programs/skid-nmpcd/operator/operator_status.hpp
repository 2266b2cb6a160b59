// The loop's snapshot as the Status message of GetStatus and Watch (docs/operator.md, "Status"):
// mode, reasons, mission and progress, estimate, reference and the tracking error in the
// reference's frame, wheels, plan, timing, gate, estimator, lease and results.
#pragma once
#include <string>

#include "skid-nmpcd/operator_link.hpp"
#include "skid/operator/v1/operator.pb.h"

namespace skid {

namespace operator_v1 = ::skid::operator_::v1;

operator_v1::Mode mode_of(State state);

// The tracking error of `estimate` against `reference`, in the reference's frame: along-track
// + ahead of the reference point, cross-track + left of its heading, heading error wrapped.
struct FrameError {
  double along_m = 0.0, cross_m = 0.0, heading_rad = 0.0;
};
FrameError frame_error(const Pose& estimate, const Pose& reference);

// What the server adds to the loop's state.
struct InterfaceState {
  std::string loaded_mission_id;
  bool lease_held = false;
  std::string lease_holder;
  double lease_expires_in_s = 0.0;
};

void fill_status(const LoopSnapshot& snapshot, const InterfaceState& interface,
                 operator_v1::Status* status);

}  // namespace skid
