// JSON for the tools' --summary-json files, on nlohmann-json. Objects keep the order in which
// their keys are set (ordered_json), so a summary reads in the order its struct declares; NaN
// and Inf are written as null, so a summary stays valid JSON.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "skid/metrics.hpp"
#include "skid/protocol.hpp"

namespace skid {

using Json = nlohmann::ordered_json;

// A LatencyHistogram reduced to what the summaries report [us].
struct LatencySummary {
  double median = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;
  long count = 0;
};
LatencySummary summarize(const LatencyHistogram& h);

Json json_latency(const LatencySummary& s);             // {"median", "p99", "p999", "max", "count"}
// The whole distribution for plots: [[t_us, share_faster], ...] at the histogram's non-empty bins
// (LatencyHistogram::cdf_csv). Built after the loop has stopped.
Json json_cdf(const LatencyHistogram& h);
Json json_error_stats(const ErrorStats& e);             // {"avg", "rms", "max", "count"}
Json json_counts(const protocol::RejectCounters& c);    // {"received", "accepted", "rejected_total", "rejected": {reason: n}}

std::string json_text(const Json& j);  // indented by 2
bool write_json_file(const std::string& path, const Json& j, std::string* error);

}  // namespace skid
