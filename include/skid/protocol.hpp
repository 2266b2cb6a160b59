// Wire formats between skid-nmpcd, the VSLAM / wheel-speed senders and the low-level controller
// (docs/protocol.md has the byte tables). Fixed-size little-endian messages, encoded byte by byte
// (portable, no struct memcpy):
//
//   header (20 bytes) | payload (fixed per type) | [tag (16 bytes)] | CRC-32 (4 bytes, IEEE)
//   header = magic u32 | version u16 | type u16 | sequence u32 | sender_time_ns u64
// Version 2. The tag (optional datagram authentication, type bit 15 set) is HMAC-SHA256 over
// header and payload, truncated; the CRC covers everything before it.
//
// No allocation, no I/O, no clocks: the receive time enters as an argument, so the daemon's
// real-time loop can call everything here. Only RejectCounters::to_string() allocates.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

#include "skid/enum_names.hpp"

namespace skid {
namespace protocol {

constexpr std::uint32_t kMagic = 0x44494B53u;  // bytes 'S' 'K' 'I' 'D' on the wire
constexpr std::uint16_t kVersion = 2;
// The previous version (WHEEL_COMMAND without the trajectory time): rejected with its own reason,
// kUnsupportedVersion, so that a not yet upgraded peer is told apart from garbage.
constexpr std::uint16_t kVersion1 = 1;
// Type field bit 15: the datagram carries an authentication tag (docs/protocol.md,
// "Authentication"); bits 0..14 are the MessageType.
constexpr std::uint16_t kAuthFlag = 0x8000u;

enum class MessageType : std::uint16_t {
  kPose = 1,         // VSLAM -> daemon
  kWheelSpeeds = 2,  // low-level controller (or skid-sim) -> daemon
  kWheelCommand = 3, // daemon -> low-level controller (or skid-sim)
};
const char* to_string(MessageType t);  // "pose", "wheel_speeds", "wheel_command", "unknown"

// What the low-level controller does with a WHEEL_COMMAND.
enum class CommandMode : std::uint32_t {
  kRun = 1,   // track right/left wheel speeds
  kHold = 2,  // hold the platform at rest (speeds are 0 on the wire; brakes engaged)
  kStop = 3,  // stop: ramp to zero and stay (safety stop); speeds are 0 on the wire
};
const char* to_string(CommandMode m);  // "run", "hold", "stop", "unknown"

constexpr std::size_t kHeaderSize = 20;
constexpr std::size_t kCrcSize = 4;
constexpr std::size_t kPosePayloadSize = 40;         // 5 x 8
constexpr std::size_t kWheelSpeedsPayloadSize = 40;  // 5 x 8
constexpr std::size_t kWheelCommandPayloadSize = 36; // 8 + 8 + 4 + 4 + 4 + 8
// HMAC-SHA256 truncated to its first 16 bytes (128 bits: RFC 2104's "not less than half the
// hash output"; a forger's chance per datagram is 2^-128).
constexpr std::size_t kAuthTagSize = 16;
constexpr std::size_t kPoseSize = kHeaderSize + kPosePayloadSize + kCrcSize;                  // 64
constexpr std::size_t kWheelSpeedsSize = kHeaderSize + kWheelSpeedsPayloadSize + kCrcSize;    // 64
constexpr std::size_t kWheelCommandSize = kHeaderSize + kWheelCommandPayloadSize + kCrcSize;  // 60
// A buffer of this size holds any message, authenticated ones included.
constexpr std::size_t kMaxMessageSize = 64 + kAuthTagSize;
// Size of an unauthenticated message of type t on the wire (0 for an unknown type); an
// authenticated one is kAuthTagSize longer.
constexpr std::size_t message_size(MessageType t) {
  return t == MessageType::kPose           ? kPoseSize
         : t == MessageType::kWheelSpeeds  ? kWheelSpeedsSize
         : t == MessageType::kWheelCommand ? kWheelCommandSize
                                           : 0;
}

struct Header {
  std::uint32_t magic = kMagic;
  std::uint16_t version = kVersion;
  MessageType type = MessageType::kPose;
  std::uint32_t sequence = 0;        // per stream, +1 per message, wraps at 2^32
  std::uint64_t sender_time_ns = 0;  // sender's clock when sent (e.g. CLOCK_MONOTONIC)
  bool authenticated = false;        // type bit 15 set and the tag verified
};

// VSLAM pose of the body frame in the world frame.
struct PoseMessage {
  std::uint32_t sequence = 0;
  std::uint64_t sender_time_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double alpha_rad = 0.0;             // heading; any representative (receiver unwraps)
  std::uint64_t capture_time_ns = 0;  // when the images were taken (sender's clock), <= send time
  double quality = 1.0;               // [0, 1]; 1 when the sender has no quality measure
};

// Measured wheel angular speeds, wheels in the paper's order FL, FR, RR, RL.
struct WheelSpeedsMessage {
  std::uint32_t sequence = 0;
  std::uint64_t sender_time_ns = 0;
  std::array<double, 4> wheel_rad_s = {0.0, 0.0, 0.0, 0.0};  // FL, FR, RR, RL [rad/s]
  std::uint64_t sample_time_ns = 0;  // when the speeds were sampled (sender's clock)
};
enum WheelIndex : int { kFL = 0, kFR = 1, kRR = 2, kRL = 3 };

struct WheelCommandMessage {
  std::uint32_t sequence = 0;
  std::uint64_t sender_time_ns = 0;
  double right_rad_s = 0.0;
  double left_rad_s = 0.0;
  CommandMode mode = CommandMode::kStop;
  std::uint32_t pose_sequence = 0;   // sequence of the newest POSE the command was computed from
  std::uint32_t wheel_sequence = 0;  // sequence of the newest WHEEL_SPEEDS used
  // The trajectory time the command was computed for (daemon's trajectory clock, s; >= 0): the
  // platform's receiver can score against, or log, the reference the daemon was tracking.
  double trajectory_time_s = 0.0;
};

// Why a packet was dropped. kNone means accepted.
enum class RejectReason : int {
  kNone = 0,
  kWrongSize,      // length differs from the type's fixed size (or shorter than a header)
  kBadMagic,
  kBadVersion,
  kBadType,        // unknown type, or not the type expected on this stream
  kBadCrc,
  kNonFinite,      // NaN or Inf in a floating-point field
  kOutOfRange,     // implausible value (see Limits) or invalid mode
  kStale,          // sequence number older than the newest accepted one (SequenceFilter)
  kDuplicate,      // sequence number equal to the newest accepted one (SequenceFilter)
  kForeignSender,  // source address not allowed (counted by the socket layer, not decode())
  kUnsupportedVersion,  // version 1 (the previous protocol): a peer not yet upgraded
  kBadAuth,        // authentication on and tag missing or wrong, or a tag with authentication off
  kCount
};
constexpr int kNumRejectReasons = static_cast<int>(RejectReason::kCount);
// snake_case names, usable as JSON keys: "none", "wrong_size", "bad_magic", ... "foreign_sender".
const char* to_string(RejectReason r);

// Plausibility limits applied by decode() (daemon.limits / simulator.limits in the YAML).
// Every bound is strict: a value is accepted when |value| < limit.
struct Limits {
  double max_abs_position_m = 1e4;        // |x|, |y| of POSE
  double max_abs_heading_rad = 1e4;       // |alpha| of POSE (may be unwrapped: many turns allowed)
  double max_abs_wheel_speed_rad_s = 50;  // each wheel of WHEEL_SPEEDS
  double max_abs_command_rad_s = 50;      // right / left of WHEEL_COMMAND
  // POSE quality must be in [0, 1], WHEEL_COMMAND mode one of CommandMode and its trajectory
  // time >= 0 (not configurable).
  bool IsValid(std::string* error) const;  // every limit finite and > 0
  // The YAML keys, f(key, &field) (src/config/config_section.hpp walks them).
  template <typename F>
  void for_each_field(F&& f) {
    f("max_abs_position_m", &max_abs_position_m);
    f("max_abs_heading_rad", &max_abs_heading_rad);
    f("max_abs_wheel_speed_rad_s", &max_abs_wheel_speed_rad_s);
    f("max_abs_command_rad_s", &max_abs_command_rad_s);
  }
};

// Key of the optional datagram authentication (HMAC-SHA256, libsodium). Loaded from a file by the
// applications (src/app_config/auth_key.hpp); size 0 means authentication off.
struct AuthKey {
  static constexpr std::size_t kMinBytes = 32;  // 256 bits, SHA-256's output size
  static constexpr std::size_t kMaxBytes = 64;  // SHA-256's block: a longer key is hashed first
  std::array<std::uint8_t, kMaxBytes> bytes{};
  std::size_t size = 0;
  bool enabled() const { return size > 0; }
};
// The truncated tag of data[0 .. length) (header and payload) under key (enabled()).
void auth_tag(const AuthKey& key, const std::uint8_t* data, std::size_t length,
              std::uint8_t tag[kAuthTagSize]);

// Encode into buffer[0 .. size) and return the size written (kPoseSize, ...; kAuthTagSize more
// with an enabled key), or 0 when capacity is too small. The header's magic, version and type
// are filled in; values are not validated. With an enabled key the datagram is signed: type bit
// 15 set, the tag after the payload.
std::size_t encode(const PoseMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key = nullptr);
std::size_t encode(const WheelSpeedsMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key = nullptr);
std::size_t encode(const WheelCommandMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key = nullptr);

// Checks, in order: length >= header + CRC (kWrongSize), magic, version (1: kUnsupportedVersion,
// other than 2: kBadVersion), known type, length == message_size(type) (+ kAuthTagSize with the
// tag flag; kWrongSize), CRC, authentication (kBadAuth: with an enabled key the tag must be there
// and right; without one no tag may be there). Does not check the payload. On kNone *out holds
// the header. Use it to dispatch a packet of unknown type; the typed decode() does all of this too.
RejectReason decode_header(const std::uint8_t* buffer, std::size_t length, Header* out,
                           const AuthKey* key = nullptr);

// Full decode of one packet: decode_header(), the expected type (kBadType otherwise), then the
// payload: non-finite values (kNonFinite) and the limits (kOutOfRange). *out is written only on
// kNone. Sequence numbers are not judged here: pass them through a SequenceFilter.
RejectReason decode(const std::uint8_t* buffer, std::size_t length, PoseMessage* out,
                    const Limits& limits = Limits(), const AuthKey* key = nullptr);
RejectReason decode(const std::uint8_t* buffer, std::size_t length, WheelSpeedsMessage* out,
                    const Limits& limits = Limits(), const AuthKey* key = nullptr);
RejectReason decode(const std::uint8_t* buffer, std::size_t length, WheelCommandMessage* out,
                    const Limits& limits = Limits(), const AuthKey* key = nullptr);

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF; the zlib /
// PNG / Ethernet CRC; crc32("123456789") = 0xCBF43926).
std::uint32_t crc32(const std::uint8_t* data, std::size_t length);

// Drops stale and repeated sequence numbers of one stream (one filter per stream and sender).
// Sequence numbers are compared in serial-number arithmetic (RFC 1982): with
// d = int32(seq - newest_accepted), d > 0 is newer (d - 1 packets were lost: counted), d == 0 a
// duplicate, d < 0 stale. So the wrap from 2^32 - 1 to 0 is just "newer".
// Sender restart: a restarted sender begins again at some lower number. Backwards packets (d < 0)
// form runs: each 1..16 above the previous backwards one (a new sender counting up, with losses).
// A backwards packet is accepted as a restart, and becomes the new reference, when it completes
//   (a) after silence, a run of 2: the run's first packet arrived at least restart_timeout_ns
//       after the newest accepted one (a packet delayed that long does not happen on the
//       platform's LAN or loopback), or
//   (b) a run of restart_run_length (a live new sender while the old one's number is recent).
// The earlier packets of the run are rejected as kStale (the first packet of a restarted sender
// is dropped), so one replayed packet never pulls a stream back. Everything else backwards is
// kStale. The first packet is always accepted.
class SequenceFilter {
 public:
  struct Params {
    std::uint64_t restart_timeout_ns = 500000000;  // 0.5 s of silence
    int restart_run_length = 3;                    // >= 2
  };
  SequenceFilter() = default;
  explicit SequenceFilter(const Params& params) : params_(params) {}

  // Judge a packet that decode() accepted, received at now_ns (receiver's monotonic clock).
  // Returns kNone (accepted: state updated), kDuplicate or kStale.
  RejectReason check(std::uint32_t sequence, std::uint64_t now_ns);
  void reset();  // forget the stream (the next packet is accepted as the first)

  bool has_accepted() const { return has_last_; }
  std::uint32_t newest() const { return last_; }      // valid when has_accepted()
  std::uint64_t lost() const { return lost_; }        // gaps in accepted numbers
  std::uint64_t restarts() const { return restarts_; }
  const Params& params() const { return params_; }

 private:
  Params params_;
  bool has_last_ = false;
  std::uint32_t last_ = 0;
  std::uint64_t last_accept_ns_ = 0;
  bool has_candidate_ = false;  // rule (b): run of consecutive backwards numbers
  std::uint32_t candidate_ = 0;
  int candidate_run_ = 0;
  std::uint64_t run_start_ns_ = 0;  // arrival of the run's first packet
  std::uint64_t lost_ = 0;
  std::uint64_t restarts_ = 0;
};

// One counter per RejectReason (kNone counts accepted packets). No allocation in add().
struct RejectCounters {
  std::array<std::uint64_t, kNumRejectReasons> count{};
  void add(RejectReason r) { ++count[static_cast<std::size_t>(r)]; }
  std::uint64_t operator[](RejectReason r) const { return count[static_cast<std::size_t>(r)]; }
  std::uint64_t accepted() const { return count[0]; }
  std::uint64_t rejected() const;  // sum over every reason except kNone
  std::uint64_t received() const { return accepted() + rejected(); }
  RejectCounters& operator+=(const RejectCounters& o);
  // One line for logs and summaries, only the non-zero reasons:
  // "accepted 1200, rejected 3 (bad_crc 2, stale 1)" or "accepted 1200, rejected 0".
  std::string to_string() const;
};

// Side speeds under the skid-steer assumption (right wheels share one speed, left another) and
// the front/rear disagreement that the assumption hides, as a slip indicator.
struct SideSpeeds {
  double right_rad_s = 0.0;       // mean(FR, RR)
  double left_rad_s = 0.0;        // mean(FL, RL)
  double right_slip_rad_s = 0.0;  // FR - RR (signed: front faster > 0)
  double left_slip_rad_s = 0.0;   // FL - RL
  double max_abs_slip_rad_s() const;
};
SideSpeeds side_speeds(const std::array<double, 4>& wheel_rad_s);  // FL, FR, RR, RL
inline SideSpeeds side_speeds(const WheelSpeedsMessage& m) { return side_speeds(m.wheel_rad_s); }

}  // namespace protocol
}  // namespace skid

// The protocol's names (logs, JSON summaries): one table per enum.
namespace skid {

template <>
struct EnumNames<protocol::MessageType> {
  using T = protocol::MessageType;
  static constexpr EnumName<T> kTable[] = {
      {T::kPose, "pose"}, {T::kWheelSpeeds, "wheel_speeds"}, {T::kWheelCommand, "wheel_command"}};
};

template <>
struct EnumNames<protocol::CommandMode> {
  using T = protocol::CommandMode;
  static constexpr EnumName<T> kTable[] = {{T::kRun, "run"}, {T::kHold, "hold"}, {T::kStop, "stop"}};
};

template <>
struct EnumNames<protocol::RejectReason> {
  using T = protocol::RejectReason;
  static constexpr EnumName<T> kTable[] = {
      {T::kNone, "none"},          {T::kWrongSize, "wrong_size"},
      {T::kBadMagic, "bad_magic"}, {T::kBadVersion, "bad_version"},
      {T::kBadType, "bad_type"},   {T::kBadCrc, "bad_crc"},
      {T::kNonFinite, "non_finite"}, {T::kOutOfRange, "out_of_range"},
      {T::kStale, "stale"},        {T::kDuplicate, "duplicate"},
      {T::kForeignSender, "foreign_sender"}, {T::kUnsupportedVersion, "unsupported_version"},
      {T::kBadAuth, "bad_auth"}};
};

}  // namespace skid
