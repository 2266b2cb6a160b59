// The daemon's Status (proto/skid/operator/v1/operator.proto) as the JSON that the page and the
// Foxglove channel /skid/status show (docs/view.md, "What the page shows"): one flat object of
// numbers and short strings, field names with their units.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "skid-view/link_state.hpp"
#include "skid/operator/v1/operator.pb.h"

namespace skid::view {

namespace v1 = ::skid::operator_::v1;

// "RUN", "WAIT_DATA", ... (the mode without its MODE_ prefix, as skid-nmpcctl prints it).
std::string mode_name(v1::Mode mode);

// Mode, reasons, mission, progress, estimate, reference, errors, wheels and their bounds,
// timing, gate, lease, estimator counters and the latest result, flat.
nlohmann::json status_fields(const v1::Status& status);

nlohmann::json link_fields(const LinkState& link);

// The page's message for one status: {"type":"status","link":..,"status":..,"plan":[[x,y,a],..]}.
std::string page_status_message(const v1::Status& status, const LinkState& link);
// The page's message while there is no status stream: {"type":"link","link":..}.
std::string page_link_message(const LinkState& link);

}  // namespace skid::view
