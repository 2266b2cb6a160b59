// Wire formats: byte-by-byte little-endian encoding, CRC-32, validation, sequence filtering.
#include "skid/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <sodium.h>

#include "skid/check.hpp"

namespace skid {
namespace protocol {
namespace {

// --- little-endian primitives (independent of the host's byte order) --------------------------
void put_u16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_u64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
// IEEE 754 binary64 bit pattern, sent as a u64 (memcpy of one scalar into its bits is
// well-defined and independent of struct layout; the byte order is fixed by put_u64).
void put_f64(std::uint8_t* p, double v) {
  std::uint64_t bits;
  static_assert(sizeof(bits) == sizeof(v), "binary64 expected");
  std::memcpy(&bits, &v, sizeof(bits));
  put_u64(p, bits);
}
std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
std::uint64_t get_u64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
double get_f64(const std::uint8_t* p) {
  const std::uint64_t bits = get_u64(p);
  double v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

struct CrcTable {
  std::uint32_t t[256];
  constexpr CrcTable() : t() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
      t[i] = c;
    }
  }
};
constexpr CrcTable kCrcTable;  // built by the compiler: no start-up order or first-call cost

bool signing(const AuthKey* key) { return key != nullptr && key->enabled(); }

// Header at p[0..20); returns the payload pointer.
std::uint8_t* put_header(std::uint8_t* p, MessageType type, std::uint32_t seq, std::uint64_t t_ns,
                         bool signed_datagram) {
  put_u32(p + 0, kMagic);
  put_u16(p + 4, kVersion);
  put_u16(p + 6, static_cast<std::uint16_t>(static_cast<std::uint16_t>(type) |
                                            (signed_datagram ? kAuthFlag : 0u)));
  put_u32(p + 8, seq);
  put_u64(p + 12, t_ns);
  return p + kHeaderSize;
}
// After header and payload (`body` bytes): the tag when signing, then the CRC over everything
// before it. Returns the datagram's size.
std::size_t finish(std::uint8_t* buffer, std::size_t body, const AuthKey* key) {
  if (signing(key)) {
    auth_tag(*key, buffer, body, buffer + body);
    body += kAuthTagSize;
  }
  put_u32(buffer + body, crc32(buffer, body));
  return body + kCrcSize;
}
std::size_t wire_size(MessageType t, const AuthKey* key) {
  return message_size(t) + (signing(key) ? kAuthTagSize : 0);
}

bool known_type(std::uint16_t t) {
  return t == static_cast<std::uint16_t>(MessageType::kPose) ||
         t == static_cast<std::uint16_t>(MessageType::kWheelSpeeds) ||
         t == static_cast<std::uint16_t>(MessageType::kWheelCommand);
}

// Header checks plus the expected type; returns the payload pointer via *payload.
RejectReason check_typed(const std::uint8_t* buffer, std::size_t length, MessageType expected,
                         const AuthKey* key, Header* h, const std::uint8_t** payload) {
  const RejectReason r = decode_header(buffer, length, h, key);
  if (r != RejectReason::kNone) return r;
  if (h->type != expected) return RejectReason::kBadType;
  *payload = buffer + kHeaderSize;
  return RejectReason::kNone;
}

}  // namespace

const char* to_string(MessageType t) { return enum_name(t); }

const char* to_string(CommandMode m) { return enum_name(m); }

const char* to_string(RejectReason r) { return enum_name(r); }

bool Limits::IsValid(std::string* error) const {
  Check c("limits", error);
  c.positive("max_abs_position_m", max_abs_position_m);
  c.positive("max_abs_heading_rad", max_abs_heading_rad);
  c.positive("max_abs_wheel_speed_rad_s", max_abs_wheel_speed_rad_s);
  c.positive("max_abs_command_rad_s", max_abs_command_rad_s);
  return c.ok();
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t length) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < length; ++i) c = kCrcTable.t[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void auth_tag(const AuthKey& key, const std::uint8_t* data, std::size_t length,
              std::uint8_t tag[kAuthTagSize]) {
  // The multi-part API takes a key of any length (the one-shot one wants exactly 32 bytes).
  // No allocation: the state and the full MAC live on the stack.
  crypto_auth_hmacsha256_state st;
  unsigned char mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_init(&st, key.bytes.data(), key.size);
  crypto_auth_hmacsha256_update(&st, data, length);
  crypto_auth_hmacsha256_final(&st, mac);
  std::memcpy(tag, mac, kAuthTagSize);
  sodium_memzero(&st, sizeof st);
}

// --- encode ----------------------------------------------------------------------------------
std::size_t encode(const PoseMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key) {
  if (buffer == nullptr || capacity < wire_size(MessageType::kPose, key)) return 0;
  std::uint8_t* p = put_header(buffer, MessageType::kPose, m.sequence, m.sender_time_ns, signing(key));
  put_f64(p + 0, m.x_m);
  put_f64(p + 8, m.y_m);
  put_f64(p + 16, m.alpha_rad);
  put_u64(p + 24, m.capture_time_ns);
  put_f64(p + 32, m.quality);
  return finish(buffer, kHeaderSize + kPosePayloadSize, key);
}

std::size_t encode(const WheelSpeedsMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key) {
  if (buffer == nullptr || capacity < wire_size(MessageType::kWheelSpeeds, key)) return 0;
  std::uint8_t* p =
      put_header(buffer, MessageType::kWheelSpeeds, m.sequence, m.sender_time_ns, signing(key));
  for (int i = 0; i < 4; ++i) put_f64(p + 8 * i, m.wheel_rad_s[static_cast<std::size_t>(i)]);
  put_u64(p + 32, m.sample_time_ns);
  return finish(buffer, kHeaderSize + kWheelSpeedsPayloadSize, key);
}

std::size_t encode(const WheelCommandMessage& m, std::uint8_t* buffer, std::size_t capacity,
                   const AuthKey* key) {
  if (buffer == nullptr || capacity < wire_size(MessageType::kWheelCommand, key)) return 0;
  std::uint8_t* p =
      put_header(buffer, MessageType::kWheelCommand, m.sequence, m.sender_time_ns, signing(key));
  put_f64(p + 0, m.right_rad_s);
  put_f64(p + 8, m.left_rad_s);
  put_u32(p + 16, static_cast<std::uint32_t>(m.mode));
  put_u32(p + 20, m.pose_sequence);
  put_u32(p + 24, m.wheel_sequence);
  put_f64(p + 28, m.trajectory_time_s);
  return finish(buffer, kHeaderSize + kWheelCommandPayloadSize, key);
}

// --- decode ----------------------------------------------------------------------------------
RejectReason decode_header(const std::uint8_t* buffer, std::size_t length, Header* out,
                           const AuthKey* key) {
  if (buffer == nullptr || length < kHeaderSize + kCrcSize) return RejectReason::kWrongSize;
  const std::uint32_t magic = get_u32(buffer + 0);
  if (magic != kMagic) return RejectReason::kBadMagic;
  const std::uint16_t version = get_u16(buffer + 4);
  if (version == kVersion1) return RejectReason::kUnsupportedVersion;
  if (version != kVersion) return RejectReason::kBadVersion;
  const std::uint16_t type_field = get_u16(buffer + 6);
  const bool tagged = (type_field & kAuthFlag) != 0;
  const std::uint16_t type = static_cast<std::uint16_t>(type_field & ~kAuthFlag);
  if (!known_type(type)) return RejectReason::kBadType;
  const MessageType mt = static_cast<MessageType>(type);
  const std::size_t body = message_size(mt) - kCrcSize + (tagged ? kAuthTagSize : 0);
  if (length != body + kCrcSize) return RejectReason::kWrongSize;
  if (get_u32(buffer + body) != crc32(buffer, body)) return RejectReason::kBadCrc;
  // Authentication after the CRC: a line error is bad_crc, bad_auth is a wrong key or a forgery.
  if (tagged != signing(key)) return RejectReason::kBadAuth;
  if (tagged) {
    std::uint8_t tag[kAuthTagSize];
    const std::size_t signed_bytes = body - kAuthTagSize;
    auth_tag(*key, buffer, signed_bytes, tag);
    if (sodium_memcmp(tag, buffer + signed_bytes, kAuthTagSize) != 0) return RejectReason::kBadAuth;
  }
  if (out) {
    out->magic = magic;
    out->version = version;
    out->type = mt;
    out->sequence = get_u32(buffer + 8);
    out->sender_time_ns = get_u64(buffer + 12);
    out->authenticated = tagged;
  }
  return RejectReason::kNone;
}

RejectReason decode(const std::uint8_t* buffer, std::size_t length, PoseMessage* out,
                    const Limits& limits, const AuthKey* key) {
  Header h;
  const std::uint8_t* p = nullptr;
  const RejectReason r = check_typed(buffer, length, MessageType::kPose, key, &h, &p);
  if (r != RejectReason::kNone) return r;
  PoseMessage m;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  m.x_m = get_f64(p + 0);
  m.y_m = get_f64(p + 8);
  m.alpha_rad = get_f64(p + 16);
  m.capture_time_ns = get_u64(p + 24);
  m.quality = get_f64(p + 32);
  if (!std::isfinite(m.x_m) || !std::isfinite(m.y_m) || !std::isfinite(m.alpha_rad) ||
      !std::isfinite(m.quality)) {
    return RejectReason::kNonFinite;
  }
  if (!(std::fabs(m.x_m) < limits.max_abs_position_m) ||
      !(std::fabs(m.y_m) < limits.max_abs_position_m) ||
      !(std::fabs(m.alpha_rad) < limits.max_abs_heading_rad) || m.quality < 0.0 ||
      m.quality > 1.0) {
    return RejectReason::kOutOfRange;
  }
  if (out) *out = m;
  return RejectReason::kNone;
}

RejectReason decode(const std::uint8_t* buffer, std::size_t length, WheelSpeedsMessage* out,
                    const Limits& limits, const AuthKey* key) {
  Header h;
  const std::uint8_t* p = nullptr;
  const RejectReason r = check_typed(buffer, length, MessageType::kWheelSpeeds, key, &h, &p);
  if (r != RejectReason::kNone) return r;
  WheelSpeedsMessage m;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  for (std::size_t i = 0; i < 4; ++i) m.wheel_rad_s[i] = get_f64(p + 8 * i);
  m.sample_time_ns = get_u64(p + 32);
  for (double w : m.wheel_rad_s) {
    if (!std::isfinite(w)) return RejectReason::kNonFinite;
  }
  for (double w : m.wheel_rad_s) {
    if (!(std::fabs(w) < limits.max_abs_wheel_speed_rad_s)) return RejectReason::kOutOfRange;
  }
  if (out) *out = m;
  return RejectReason::kNone;
}

RejectReason decode(const std::uint8_t* buffer, std::size_t length, WheelCommandMessage* out,
                    const Limits& limits, const AuthKey* key) {
  Header h;
  const std::uint8_t* p = nullptr;
  const RejectReason r = check_typed(buffer, length, MessageType::kWheelCommand, key, &h, &p);
  if (r != RejectReason::kNone) return r;
  WheelCommandMessage m;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  m.right_rad_s = get_f64(p + 0);
  m.left_rad_s = get_f64(p + 8);
  const std::uint32_t mode = get_u32(p + 16);
  m.pose_sequence = get_u32(p + 20);
  m.wheel_sequence = get_u32(p + 24);
  m.trajectory_time_s = get_f64(p + 28);
  if (!std::isfinite(m.right_rad_s) || !std::isfinite(m.left_rad_s) ||
      !std::isfinite(m.trajectory_time_s)) {
    return RejectReason::kNonFinite;
  }
  if (mode != static_cast<std::uint32_t>(CommandMode::kRun) &&
      mode != static_cast<std::uint32_t>(CommandMode::kHold) &&
      mode != static_cast<std::uint32_t>(CommandMode::kStop)) {
    return RejectReason::kOutOfRange;
  }
  m.mode = static_cast<CommandMode>(mode);
  if (!(std::fabs(m.right_rad_s) < limits.max_abs_command_rad_s) ||
      !(std::fabs(m.left_rad_s) < limits.max_abs_command_rad_s) || m.trajectory_time_s < 0.0) {
    return RejectReason::kOutOfRange;
  }
  if (out) *out = m;
  return RejectReason::kNone;
}

// --- sequence filter -------------------------------------------------------------------------
RejectReason SequenceFilter::check(std::uint32_t sequence, std::uint64_t now_ns) {
  constexpr std::int64_t kMaxRunStep = 16;
  auto accept = [&](bool restart) {
    if (restart) {
      ++restarts_;
    } else if (has_last_) {
      lost_ += static_cast<std::uint32_t>(sequence - last_) - 1u;
    }
    has_last_ = true;
    last_ = sequence;
    last_accept_ns_ = now_ns;
    has_candidate_ = false;
    candidate_run_ = 0;
    return RejectReason::kNone;
  };
  if (!has_last_) return accept(false);
  // Serial-number difference: the unsigned difference reinterpreted as two's complement.
  const std::uint32_t diff_u = sequence - last_;
  const std::int64_t d = diff_u < 0x80000000u ? static_cast<std::int64_t>(diff_u)
                                              : static_cast<std::int64_t>(diff_u) - (1LL << 32);
  if (d > 0) return accept(false);
  if (d == 0) return RejectReason::kDuplicate;
  // Backwards: extend the run of consecutive, increasing backwards numbers or start a new one.
  const std::uint32_t step_u = sequence - candidate_;
  if (has_candidate_ && step_u >= 1u && step_u <= static_cast<std::uint32_t>(kMaxRunStep)) {
    ++candidate_run_;
  } else {
    candidate_run_ = 1;
    run_start_ns_ = now_ns;
  }
  has_candidate_ = true;
  candidate_ = sequence;
  // (a) a run begun after silence needs 2 packets (never one: a replay); (b) otherwise the full
  // run length (a live new sender while the old one's numbers are recent).
  const bool after_silence = run_start_ns_ >= last_accept_ns_ &&
                             run_start_ns_ - last_accept_ns_ >= params_.restart_timeout_ns;
  const int need = after_silence ? 2 : std::max(2, params_.restart_run_length);
  if (candidate_run_ >= need) return accept(true);
  return RejectReason::kStale;
}

void SequenceFilter::reset() {
  const Params p = params_;
  *this = SequenceFilter(p);
}

// --- counters --------------------------------------------------------------------------------
std::uint64_t RejectCounters::rejected() const {
  std::uint64_t s = 0;
  for (std::size_t i = 1; i < count.size(); ++i) s += count[i];
  return s;
}

RejectCounters& RejectCounters::operator+=(const RejectCounters& o) {
  for (std::size_t i = 0; i < count.size(); ++i) count[i] += o.count[i];
  return *this;
}

std::string RejectCounters::to_string() const {
  std::string s = "accepted " + std::to_string(accepted()) + ", rejected " +
                  std::to_string(rejected());
  bool first = true;
  for (std::size_t i = 1; i < count.size(); ++i) {
    if (count[i] == 0) continue;
    s += first ? " (" : ", ";
    first = false;
    s += protocol::to_string(static_cast<RejectReason>(i));
    s += ' ';
    s += std::to_string(count[i]);
  }
  if (!first) s += ')';
  return s;
}

// --- side speeds -----------------------------------------------------------------------------
double SideSpeeds::max_abs_slip_rad_s() const {
  return std::max(std::fabs(right_slip_rad_s), std::fabs(left_slip_rad_s));
}

SideSpeeds side_speeds(const std::array<double, 4>& w) {
  SideSpeeds s;
  s.right_rad_s = 0.5 * (w[kFR] + w[kRR]);
  s.left_rad_s = 0.5 * (w[kFL] + w[kRL]);
  s.right_slip_rad_s = w[kFR] - w[kRR];
  s.left_slip_rad_s = w[kFL] - w[kRL];
  return s;
}

}  // namespace protocol
}  // namespace skid
