// The platform's outline drawn at the estimate (docs/view.md): a rectangle centred on the
// estimated pose, length along its heading. 3.7 x 2.3 m is the platform the daemon is tuned for
// (config/skid-nmpcd.yaml, "platform"); skid-view --footprint-length-m / --footprint-width-m
// change it.
#pragma once

namespace skid::view {

struct Footprint {
  double length_m = 3.7;
  double width_m = 2.3;
};

}  // namespace skid::view
