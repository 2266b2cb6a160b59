// Operator requests and mission results as plain data (fixed-size texts), for the lock-free
// hand-over between the operator interface and the real-time loop (operator_link.hpp).
#pragma once
#include <array>
#include <cstdint>
#include <cstring>

namespace skid {

struct Mission;

enum class OperatorCommand { kStart, kPause, kResume, kAbort };

// A fixed-size copy of a short text (names, ids): plain data for the queues.
struct ShortText {
  std::array<char, 64> text{};
  void set(const char* s) {
    std::strncpy(text.data(), s ? s : "", text.size() - 1);
    text.back() = '\0';
  }
  const char* c_str() const { return text.data(); }
};

struct OperatorRequest {
  uint64_t id = 0;
  OperatorCommand command = OperatorCommand::kStart;
  // kStart: a new mission (the loop takes it over; a refused one comes back through retired),
  // or null: start the mission the loop already has.
  Mission* mission = nullptr;
  // kStart of a new mission while the platform moves: the same mission prepared for the
  // platform's speed at the request (its start ramped from that speed), the splice's candidate.
  // The loop keeps one of the two and hands the other back through retired. Null: none.
  Mission* moving = nullptr;
  ShortText by;  // the client, for the mission's result ("aborted by ...")
};

// A mission's end, for the log, the summary and Watch.
struct MissionResult {
  ShortText mission_id;
  const char* outcome = "";  // completed | aborted | preempted | failed (static)
  ShortText by;              // the client, or "daemon"
  const char* detail = "";   // static: the failure's reason (off_path, ...), "" otherwise
  double time_s = 0.0;       // daemon clock
};

}  // namespace skid
