// Wire protocol: byte layout, round trips, every rejection reason, sequence filtering.
#include "skid/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace skid {
namespace protocol {
namespace {

using Buffer = std::array<std::uint8_t, kMaxMessageSize>;

PoseMessage sample_pose() {
  PoseMessage m;
  m.sequence = 0xA1B2C3D4u;
  m.sender_time_ns = 0x0102030405060708ull;
  m.x_m = 12.345;
  m.y_m = -6.5;
  m.alpha_rad = 7.0;  // unwrapped heading beyond pi is legal
  m.capture_time_ns = 0x0102030405000000ull;
  m.quality = 0.75;
  return m;
}
WheelSpeedsMessage sample_wheels() {
  WheelSpeedsMessage m;
  m.sequence = 42;
  m.sender_time_ns = 123456789012345ull;
  m.wheel_rad_s = {0.51, 0.62, 0.58, 0.49};
  m.sample_time_ns = 123456789000000ull;
  return m;
}
WheelCommandMessage sample_command() {
  WheelCommandMessage m;
  m.sequence = 7;
  m.sender_time_ns = 99;
  m.right_rad_s = 0.4;
  m.left_rad_s = -0.3;
  m.mode = CommandMode::kRun;
  m.pose_sequence = 1000;
  m.wheel_sequence = 0xFFFFFFFFu;
  m.trajectory_time_s = 12.5;
  return m;
}

void fix_crc(std::uint8_t* b, std::size_t n) {
  const std::uint32_t crc = crc32(b, n - kCrcSize);
  for (int i = 0; i < 4; ++i) b[n - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

AuthKey test_key(std::uint8_t seed, std::size_t size = 32) {
  AuthKey k;
  for (std::size_t i = 0; i < size; ++i) k.bytes[i] = static_cast<std::uint8_t>(seed + 7 * i);
  k.size = size;
  return k;
}

TEST(Crc32, KnownCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
  const std::uint8_t a = 'a';
  EXPECT_EQ(crc32(&a, 1), 0xE8B7BE43u);
}

TEST(Layout, SizesMatchTheDocumentedTables) {
  EXPECT_EQ(kPoseSize, 64u);
  EXPECT_EQ(kWheelSpeedsSize, 64u);
  EXPECT_EQ(kWheelCommandSize, 60u);
  EXPECT_EQ(kVersion, 2u);
  EXPECT_EQ(message_size(MessageType::kPose), kPoseSize);
  EXPECT_EQ(message_size(static_cast<MessageType>(9)), 0u);
  EXPECT_GE(kMaxMessageSize, kPoseSize);
  EXPECT_GE(kMaxMessageSize, kWheelCommandSize);
  EXPECT_EQ(kMaxMessageSize, kPoseSize + kAuthTagSize);  // the largest: a signed POSE
}

// The exact bytes, written out by hand from docs/protocol.md: guards the little-endian layout.
TEST(Layout, WheelCommandBytesAreLittleEndian) {
  WheelCommandMessage m;
  m.sequence = 0x11223344u;
  m.sender_time_ns = 0x8877665544332211ull;
  m.right_rad_s = 1.0;   // 0x3FF0000000000000
  m.left_rad_s = -2.0;   // 0xC000000000000000
  m.mode = CommandMode::kHold;
  m.pose_sequence = 0x01020304u;
  m.wheel_sequence = 0x0A0B0C0Du;
  m.trajectory_time_s = 3.5;  // 0x400C000000000000
  Buffer b{};
  ASSERT_EQ(encode(m, b.data(), b.size()), kWheelCommandSize);
  const std::vector<std::uint8_t> expected = {
      0x53, 0x4B, 0x49, 0x44,  // magic "SKID"
      0x02, 0x00,              // version 2
      0x03, 0x00,              // type WHEEL_COMMAND
      0x44, 0x33, 0x22, 0x11,  // sequence
      0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88,  // sender time
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xF0, 0x3F,  // right 1.0
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xC0,  // left -2.0
      0x02, 0x00, 0x00, 0x00,  // mode HOLD
      0x04, 0x03, 0x02, 0x01,  // pose sequence
      0x0D, 0x0C, 0x0B, 0x0A,  // wheel sequence
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x40,  // trajectory time 3.5 s
  };
  ASSERT_EQ(expected.size(), kWheelCommandSize - kCrcSize);
  for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(b[i], expected[i]) << "byte " << i;
  const std::uint32_t crc = crc32(expected.data(), expected.size());
  EXPECT_EQ(b[56], crc & 0xFF);
  EXPECT_EQ(b[59], crc >> 24);
}

TEST(Encode, TooSmallBufferWritesNothing) {
  Buffer b{};
  EXPECT_EQ(encode(sample_pose(), b.data(), kPoseSize - 1), 0u);
  EXPECT_EQ(encode(sample_wheels(), nullptr, 100), 0u);
  EXPECT_EQ(encode(sample_command(), b.data(), kWheelCommandSize - 1), 0u);
  for (auto byte : b) EXPECT_EQ(byte, 0);
}

TEST(RoundTrip, Pose) {
  Buffer b{};
  const PoseMessage in = sample_pose();
  const std::size_t n = encode(in, b.data(), b.size());
  ASSERT_EQ(n, kPoseSize);
  PoseMessage out;
  out.x_m = -1;
  ASSERT_EQ(decode(b.data(), n, &out), RejectReason::kNone);
  EXPECT_EQ(out.sequence, in.sequence);
  EXPECT_EQ(out.sender_time_ns, in.sender_time_ns);
  EXPECT_EQ(out.x_m, in.x_m);  // bit-exact: the double's pattern travels unchanged
  EXPECT_EQ(out.y_m, in.y_m);
  EXPECT_EQ(out.alpha_rad, in.alpha_rad);
  EXPECT_EQ(out.capture_time_ns, in.capture_time_ns);
  EXPECT_EQ(out.quality, in.quality);
  Header h;
  ASSERT_EQ(decode_header(b.data(), n, &h), RejectReason::kNone);
  EXPECT_EQ(h.type, MessageType::kPose);
  EXPECT_EQ(h.sequence, in.sequence);
  EXPECT_EQ(h.sender_time_ns, in.sender_time_ns);
}

TEST(RoundTrip, WheelSpeeds) {
  Buffer b{};
  const WheelSpeedsMessage in = sample_wheels();
  const std::size_t n = encode(in, b.data(), b.size());
  ASSERT_EQ(n, kWheelSpeedsSize);
  WheelSpeedsMessage out;
  ASSERT_EQ(decode(b.data(), n, &out), RejectReason::kNone);
  EXPECT_EQ(out.sequence, in.sequence);
  EXPECT_EQ(out.sender_time_ns, in.sender_time_ns);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(out.wheel_rad_s[i], in.wheel_rad_s[i]) << i;
  EXPECT_EQ(out.sample_time_ns, in.sample_time_ns);
}

TEST(RoundTrip, WheelCommandEveryMode) {
  for (CommandMode mode : {CommandMode::kRun, CommandMode::kHold, CommandMode::kStop}) {
    Buffer b{};
    WheelCommandMessage in = sample_command();
    in.mode = mode;
    const std::size_t n = encode(in, b.data(), b.size());
    ASSERT_EQ(n, kWheelCommandSize);
    WheelCommandMessage out;
    ASSERT_EQ(decode(b.data(), n, &out), RejectReason::kNone);
    EXPECT_EQ(out.mode, mode);
    EXPECT_EQ(out.right_rad_s, in.right_rad_s);
    EXPECT_EQ(out.left_rad_s, in.left_rad_s);
    EXPECT_EQ(out.pose_sequence, in.pose_sequence);
    EXPECT_EQ(out.wheel_sequence, in.wheel_sequence);
    EXPECT_EQ(out.trajectory_time_s, in.trajectory_time_s);
    EXPECT_EQ(out.sequence, in.sequence);
  }
}

TEST(RoundTrip, RandomValuesAreBitExact) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-9999.0, 9999.0), w(-49.0, 49.0), q(0.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    PoseMessage p;
    p.sequence = static_cast<std::uint32_t>(rng());
    p.sender_time_ns = rng();
    p.x_m = pos(rng);
    p.y_m = pos(rng);
    p.alpha_rad = pos(rng);
    p.capture_time_ns = rng();
    p.quality = q(rng);
    Buffer b{};
    PoseMessage out;
    ASSERT_EQ(decode(b.data(), encode(p, b.data(), b.size()), &out), RejectReason::kNone);
    ASSERT_EQ(std::memcmp(&out.x_m, &p.x_m, sizeof(double)), 0);
    ASSERT_EQ(out.alpha_rad, p.alpha_rad);
    ASSERT_EQ(out.capture_time_ns, p.capture_time_ns);

    WheelSpeedsMessage ws;
    for (auto& v : ws.wheel_rad_s) v = w(rng);
    ws.sample_time_ns = rng();
    WheelSpeedsMessage wout;
    ASSERT_EQ(decode(b.data(), encode(ws, b.data(), b.size()), &wout), RejectReason::kNone);
    ASSERT_EQ(wout.wheel_rad_s, ws.wheel_rad_s);
  }
}

// --- rejections -------------------------------------------------------------------------------

// Every message type, plain and signed: each flipped bit of a datagram sent with its CRC left as
// it was is rejected, after the header's first 8 bytes (magic, version, type) by the CRC, and
// the output is left untouched (docs/protocol.md, the CRC covers every byte before it).
template <typename M> M sample();
template <> PoseMessage sample<PoseMessage>() { return sample_pose(); }
template <> WheelSpeedsMessage sample<WheelSpeedsMessage>() { return sample_wheels(); }
template <> WheelCommandMessage sample<WheelCommandMessage>() { return sample_command(); }

template <typename M>
class EveryMessage : public ::testing::Test {};
using MessageTypes = ::testing::Types<PoseMessage, WheelSpeedsMessage, WheelCommandMessage>;
TYPED_TEST_SUITE(EveryMessage, MessageTypes);

TYPED_TEST(EveryMessage, EveryFlippedBitIsCaughtByTheCrcOrAnEarlierCheck) {
  const AuthKey key = test_key(5);
  for (const AuthKey* k : {static_cast<const AuthKey*>(nullptr), &key}) {
    Buffer b{};
    const std::size_t n = encode(sample<TypeParam>(), b.data(), b.size(), k);
    TypeParam out;
    ASSERT_EQ(decode(b.data(), n, &out, Limits(), k), RejectReason::kNone);
    for (std::size_t byte = 0; byte < n; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        Buffer c = b;
        c[byte] ^= static_cast<std::uint8_t>(1u << bit);
        TypeParam untouched;
        untouched.sequence = 555;
        const RejectReason r = decode(c.data(), n, &untouched, Limits(), k);
        EXPECT_NE(r, RejectReason::kNone) << "signed " << (k != nullptr) << " byte " << byte << " bit " << bit;
        if (byte >= 8) {
          EXPECT_EQ(r, RejectReason::kBadCrc) << "signed " << (k != nullptr) << " byte " << byte << " bit " << bit;
        }
        EXPECT_EQ(untouched.sequence, 555u);
      }
    }
  }
}

TEST(Reject, PayloadByteFlipIsBadCrcAndLeavesOutputUntouched) {
  Buffer b{};
  const std::size_t n = encode(sample_wheels(), b.data(), b.size());
  b[kHeaderSize + 3] ^= 0x40;
  WheelSpeedsMessage out;
  out.sequence = 555;
  EXPECT_EQ(decode(b.data(), n, &out), RejectReason::kBadCrc);
  EXPECT_EQ(out.sequence, 555u);
}

TEST(Reject, TruncatedOrPaddedIsWrongSize) {
  Buffer b{};
  const std::size_t n = encode(sample_pose(), b.data(), b.size());
  PoseMessage out;
  EXPECT_EQ(decode(b.data(), n - 1, &out), RejectReason::kWrongSize);
  EXPECT_EQ(decode(b.data(), 0, &out), RejectReason::kWrongSize);
  EXPECT_EQ(decode(b.data(), 10, &out), RejectReason::kWrongSize);  // shorter than a header
  EXPECT_EQ(decode(nullptr, n, &out), RejectReason::kWrongSize);
  std::vector<std::uint8_t> longer(b.begin(), b.begin() + n);
  longer.push_back(0);
  EXPECT_EQ(decode(longer.data(), longer.size(), &out), RejectReason::kWrongSize);
}

TEST(Reject, BadMagicVersionType) {
  Buffer b{};
  const std::size_t n = encode(sample_command(), b.data(), b.size());
  WheelCommandMessage out;
  {
    Buffer c = b;
    c[0] = 'X';
    EXPECT_EQ(decode(c.data(), n, &out), RejectReason::kBadMagic);
  }
  {
    Buffer c = b;
    c[4] = 3;  // version 3 (CRC recomputed: the version check itself must reject)
    fix_crc(c.data(), n);
    EXPECT_EQ(decode(c.data(), n, &out), RejectReason::kBadVersion);
    c[4] = 0;
    fix_crc(c.data(), n);
    EXPECT_EQ(decode(c.data(), n, &out), RejectReason::kBadVersion);
  }
  {
    // Version 1 has its own reason (a peer not yet upgraded), whatever its size and CRC: a
    // version-1 WHEEL_COMMAND was 52 bytes.
    Buffer c = b;
    c[4] = 1;
    EXPECT_EQ(decode(c.data(), n, &out), RejectReason::kUnsupportedVersion);
    fix_crc(c.data(), 52);
    EXPECT_EQ(decode(c.data(), 52, &out), RejectReason::kUnsupportedVersion);
    Header h;
    EXPECT_EQ(decode_header(c.data(), 52, &h), RejectReason::kUnsupportedVersion);
  }
  {
    Buffer c = b;
    c[6] = 77;  // unknown type
    EXPECT_EQ(decode(c.data(), n, &out), RejectReason::kBadType);
    Header h;
    EXPECT_EQ(decode_header(c.data(), n, &h), RejectReason::kBadType);
  }
  // A valid message of another type on this stream.
  Buffer p{};
  const std::size_t np = encode(sample_pose(), p.data(), p.size());
  EXPECT_EQ(decode(p.data(), np, &out), RejectReason::kBadType);
  WheelSpeedsMessage wout;  // same size as POSE: only the type tells them apart
  EXPECT_EQ(decode(p.data(), np, &wout), RejectReason::kBadType);
}

TEST(Reject, NonFiniteEveryFloatField) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (double v : bad) {
    for (int field = 0; field < 4; ++field) {
      PoseMessage m = sample_pose();
      double* f[] = {&m.x_m, &m.y_m, &m.alpha_rad, &m.quality};
      *f[field] = v;
      Buffer b{};
      PoseMessage out;
      EXPECT_EQ(decode(b.data(), encode(m, b.data(), b.size()), &out), RejectReason::kNonFinite)
          << "pose field " << field;
    }
    for (int wheel = 0; wheel < 4; ++wheel) {
      WheelSpeedsMessage m = sample_wheels();
      m.wheel_rad_s[wheel] = v;
      Buffer b{};
      WheelSpeedsMessage out;
      EXPECT_EQ(decode(b.data(), encode(m, b.data(), b.size()), &out), RejectReason::kNonFinite)
          << "wheel " << wheel;
    }
    for (int side = 0; side < 2; ++side) {
      WheelCommandMessage m = sample_command();
      (side == 0 ? m.right_rad_s : m.left_rad_s) = v;
      Buffer b{};
      WheelCommandMessage out;
      EXPECT_EQ(decode(b.data(), encode(m, b.data(), b.size()), &out), RejectReason::kNonFinite)
          << "side " << side;
    }
    WheelCommandMessage m = sample_command();
    m.trajectory_time_s = v;
    Buffer b{};
    WheelCommandMessage out;
    EXPECT_EQ(decode(b.data(), encode(m, b.data(), b.size()), &out), RejectReason::kNonFinite)
        << "trajectory time";
  }
}

TEST(Reject, OutOfRangeAgainstLimits) {
  Limits lim;
  lim.max_abs_position_m = 100.0;
  lim.max_abs_heading_rad = 50.0;
  lim.max_abs_wheel_speed_rad_s = 5.0;
  lim.max_abs_command_rad_s = 2.0;
  Buffer b{};
  auto pose_reason = [&](const PoseMessage& m) {
    PoseMessage out;
    return decode(b.data(), encode(m, b.data(), b.size()), &out, lim);
  };
  PoseMessage p = sample_pose();
  EXPECT_EQ(pose_reason(p), RejectReason::kNone);
  p.x_m = 99.9;
  EXPECT_EQ(pose_reason(p), RejectReason::kNone);
  p.x_m = 100.0;  // strict bound
  EXPECT_EQ(pose_reason(p), RejectReason::kOutOfRange);
  p = sample_pose();
  p.y_m = -150.0;
  EXPECT_EQ(pose_reason(p), RejectReason::kOutOfRange);
  p = sample_pose();
  p.alpha_rad = -51.0;
  EXPECT_EQ(pose_reason(p), RejectReason::kOutOfRange);
  p = sample_pose();
  p.quality = 1.01;
  EXPECT_EQ(pose_reason(p), RejectReason::kOutOfRange);
  p.quality = -0.01;
  EXPECT_EQ(pose_reason(p), RejectReason::kOutOfRange);
  p.quality = 0.0;
  EXPECT_EQ(pose_reason(p), RejectReason::kNone);
  // Default limits: |x| < 1e4 m.
  p = sample_pose();
  p.x_m = 2e4;
  PoseMessage out;
  EXPECT_EQ(decode(b.data(), encode(p, b.data(), b.size()), &out), RejectReason::kOutOfRange);

  WheelSpeedsMessage w = sample_wheels();
  w.wheel_rad_s[kRR] = -5.5;
  WheelSpeedsMessage wout;
  EXPECT_EQ(decode(b.data(), encode(w, b.data(), b.size()), &wout, lim), RejectReason::kOutOfRange);
  w.wheel_rad_s[kRR] = 60.0;  // beyond the default 50 rad/s too
  EXPECT_EQ(decode(b.data(), encode(w, b.data(), b.size()), &wout), RejectReason::kOutOfRange);

  WheelCommandMessage c = sample_command();
  c.left_rad_s = 2.5;
  WheelCommandMessage cout_;
  EXPECT_EQ(decode(b.data(), encode(c, b.data(), b.size()), &cout_, lim),
            RejectReason::kOutOfRange);
  EXPECT_EQ(decode(b.data(), encode(c, b.data(), b.size()), &cout_), RejectReason::kNone);
  c = sample_command();
  c.trajectory_time_s = -1e-9;  // a trajectory time is never negative
  EXPECT_EQ(decode(b.data(), encode(c, b.data(), b.size()), &cout_), RejectReason::kOutOfRange);
  c.trajectory_time_s = 0.0;
  EXPECT_EQ(decode(b.data(), encode(c, b.data(), b.size()), &cout_), RejectReason::kNone);
}

TEST(Reject, InvalidModeIsOutOfRange) {
  for (std::uint32_t mode : {0u, 4u, 0xFFFFFFFFu}) {
    WheelCommandMessage c = sample_command();
    c.mode = static_cast<CommandMode>(mode);
    Buffer b{};
    WheelCommandMessage out;
    EXPECT_EQ(decode(b.data(), encode(c, b.data(), b.size()), &out), RejectReason::kOutOfRange)
        << mode;
  }
}

TEST(Reject, RandomGarbageNeverAccepted) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 80);
  long accepted = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::uint8_t> v(static_cast<std::size_t>(len(rng)));
    for (auto& x : v) x = static_cast<std::uint8_t>(byte(rng));
    // Half of them with a valid header prefix, so the later checks get exercised.
    if (i % 2 == 0 && v.size() >= 8) {
      const std::uint8_t hdr[8] = {0x53, 0x4B, 0x49, 0x44, 2, 0, 1, 0};
      std::memcpy(v.data(), hdr, 8);
    }
    PoseMessage out;
    accepted += decode(v.data(), v.size(), &out) == RejectReason::kNone;
  }
  EXPECT_EQ(accepted, 0);
}

constexpr std::uint64_t kMs = 1000000ull;

// --- authentication ---------------------------------------------------------------------------

TEST(Auth, RightKeyAcceptedWrongKeyRejected) {
  const AuthKey key = test_key(1), other = test_key(2);
  Buffer b{};
  const std::size_t n = encode(sample_command(), b.data(), b.size(), &key);
  ASSERT_EQ(n, kWheelCommandSize + kAuthTagSize);
  EXPECT_EQ(b[7] & 0x80, 0x80) << "type bit 15 says: tagged";
  WheelCommandMessage out;
  EXPECT_EQ(decode(b.data(), n, &out, Limits(), &key), RejectReason::kNone);
  EXPECT_EQ(out.trajectory_time_s, sample_command().trajectory_time_s);
  Header h;
  ASSERT_EQ(decode_header(b.data(), n, &h, &key), RejectReason::kNone);
  EXPECT_TRUE(h.authenticated);
  EXPECT_EQ(h.type, MessageType::kWheelCommand);
  EXPECT_EQ(decode(b.data(), n, &out, Limits(), &other), RejectReason::kBadAuth);
  // Same first 32 bytes, longer key: a different key.
  const AuthKey longer = test_key(1, 40);
  EXPECT_EQ(decode(b.data(), n, &out, Limits(), &longer), RejectReason::kBadAuth);
  // Every type signs and verifies.
  PoseMessage po;
  EXPECT_EQ(decode(b.data(), encode(sample_pose(), b.data(), b.size(), &key), &po, Limits(), &key),
            RejectReason::kNone);
  WheelSpeedsMessage wo;
  EXPECT_EQ(decode(b.data(), encode(sample_wheels(), b.data(), b.size(), &key), &wo, Limits(), &key),
            RejectReason::kNone);
}

TEST(Auth, EveryFlippedTagOrSignedBitIsRejected) {
  const AuthKey key = test_key(9);
  Buffer b{};
  const std::size_t n = encode(sample_wheels(), b.data(), b.size(), &key);
  for (std::size_t byte = 8; byte < n - kCrcSize; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Buffer c = b;
      c[byte] ^= static_cast<std::uint8_t>(1u << bit);
      WheelSpeedsMessage out;
      // As sent: the CRC catches it (a line error is bad_crc) ...
      EXPECT_EQ(decode(c.data(), n, &out, Limits(), &key), RejectReason::kBadCrc) << byte;
      // ... with the CRC recomputed (a forger can do that) only the tag does.
      fix_crc(c.data(), n);
      EXPECT_EQ(decode(c.data(), n, &out, Limits(), &key), RejectReason::kBadAuth)
          << "byte " << byte << " bit " << bit;
    }
  }
}

TEST(Auth, UnauthenticatedRejectedWhenOnTaggedRejectedWhenOff) {
  const AuthKey key = test_key(3);
  Buffer b{};
  const std::size_t plain = encode(sample_pose(), b.data(), b.size());
  PoseMessage out;
  EXPECT_EQ(decode(b.data(), plain, &out, Limits(), &key), RejectReason::kBadAuth);
  const AuthKey off;  // size 0: authentication off, as nullptr
  EXPECT_EQ(decode(b.data(), plain, &out, Limits(), &off), RejectReason::kNone);
  // The flag set on a plain datagram (CRC fixed): the length no longer fits.
  Buffer c = b;
  c[7] |= 0x80;
  fix_crc(c.data(), plain);
  EXPECT_EQ(decode(c.data(), plain, &out, Limits(), &key), RejectReason::kWrongSize);
  // Stripping the tag and the flag of a signed datagram gives a plain one: rejected with the key.
  const std::size_t n = encode(sample_pose(), b.data(), b.size(), &key);
  EXPECT_EQ(decode(b.data(), n, &out), RejectReason::kBadAuth) << "a tag nobody can verify";
  Buffer s = b;
  s[7] &= 0x7F;
  std::memmove(s.data() + kPoseSize - kCrcSize, s.data() + n - kCrcSize, kCrcSize);
  fix_crc(s.data(), kPoseSize);
  EXPECT_EQ(decode(s.data(), kPoseSize, &out, Limits(), &key), RejectReason::kBadAuth);
}

TEST(Auth, ReplayOfAnAuthenticOldDatagramIsRejectedBySequence) {
  const AuthKey key = test_key(5);
  SequenceFilter f;
  std::vector<Buffer> sent;
  for (std::uint32_t s = 0; s < 50; ++s) {
    WheelSpeedsMessage m = sample_wheels();
    m.sequence = s;
    Buffer b{};
    ASSERT_EQ(encode(m, b.data(), b.size(), &key), kWheelSpeedsSize + kAuthTagSize);
    sent.push_back(b);
    WheelSpeedsMessage out;
    ASSERT_EQ(decode(b.data(), kWheelSpeedsSize + kAuthTagSize, &out, Limits(), &key), RejectReason::kNone);
    ASSERT_EQ(f.check(out.sequence, s * kMs), RejectReason::kNone);
  }
  // The tag is right (a recorded authentic datagram), the sequence filter rejects it: while the
  // stream is live, and after a silence.
  for (std::uint64_t at_ms : {50ull, 51ull, 900ull}) {
    WheelSpeedsMessage out;
    ASSERT_EQ(decode(sent[10].data(), kWheelSpeedsSize + kAuthTagSize, &out, Limits(), &key),
              RejectReason::kNone);
    EXPECT_EQ(f.check(out.sequence, at_ms * kMs), RejectReason::kStale) << at_ms;
  }
  WheelSpeedsMessage out;
  ASSERT_EQ(decode(sent[49].data(), kWheelSpeedsSize + kAuthTagSize, &out, Limits(), &key),
            RejectReason::kNone);
  EXPECT_EQ(f.check(out.sequence, 901 * kMs), RejectReason::kDuplicate);
  EXPECT_EQ(f.newest(), 49u);
}

TEST(Auth, TagIsTruncatedHmacSha256) {
  // RFC 4231 test case 2: key "Jefe", data "what do ya want for nothing?" (a key shorter than
  // AuthKey::kMinBytes is legal for HMAC; the key file loader is what refuses it).
  AuthKey k;
  const char* jefe = "Jefe";
  std::memcpy(k.bytes.data(), jefe, 4);
  k.size = 4;
  const char* data = "what do ya want for nothing?";
  std::uint8_t tag[kAuthTagSize];
  auth_tag(k, reinterpret_cast<const std::uint8_t*>(data), std::strlen(data), tag);
  const std::uint8_t want[kAuthTagSize] = {0x5b, 0xdc, 0xc1, 0x46, 0xbf, 0x60, 0x75, 0x4e,
                                           0x6a, 0x04, 0x24, 0x26, 0x08, 0x95, 0x75, 0xc7};
  EXPECT_EQ(0, std::memcmp(tag, want, kAuthTagSize));
}

// --- sequence filter --------------------------------------------------------------------------

TEST(SequenceFilter, AcceptsIncreasingCountsLossRejectsDuplicateAndStale) {
  SequenceFilter f;
  EXPECT_FALSE(f.has_accepted());
  EXPECT_EQ(f.check(100, 0), RejectReason::kNone);  // first packet: any number
  EXPECT_EQ(f.check(101, 1 * kMs), RejectReason::kNone);
  EXPECT_EQ(f.check(101, 2 * kMs), RejectReason::kDuplicate);
  EXPECT_EQ(f.check(100, 3 * kMs), RejectReason::kStale);
  EXPECT_EQ(f.check(105, 4 * kMs), RejectReason::kNone);  // 102..104 lost
  EXPECT_EQ(f.lost(), 3u);
  EXPECT_EQ(f.check(103, 5 * kMs), RejectReason::kStale);  // late reordered packet
  EXPECT_EQ(f.newest(), 105u);
  EXPECT_EQ(f.restarts(), 0u);
}

TEST(SequenceFilter, WrapAroundIsNewer) {
  SequenceFilter f;
  EXPECT_EQ(f.check(0xFFFFFFFEu, 0), RejectReason::kNone);
  EXPECT_EQ(f.check(0xFFFFFFFFu, 1), RejectReason::kNone);
  EXPECT_EQ(f.check(0u, 2), RejectReason::kNone);
  EXPECT_EQ(f.check(1u, 3), RejectReason::kNone);
  EXPECT_EQ(f.lost(), 0u);
  EXPECT_EQ(f.check(0xFFFFFFFFu, 4), RejectReason::kStale);  // from before the wrap
  EXPECT_EQ(f.check(1u, 5), RejectReason::kDuplicate);
  EXPECT_EQ(f.restarts(), 0u);
}

TEST(SequenceFilter, RestartAfterSilenceNeedsTwoDatagrams) {
  SequenceFilter::Params p;
  p.restart_timeout_ns = 500 * kMs;
  SequenceFilter f(p);
  ASSERT_EQ(f.check(50000, 0), RejectReason::kNone);
  // Within the timeout a backwards jump is stale ...
  EXPECT_EQ(f.check(0, 100 * kMs), RejectReason::kStale);
  // ... after 0.5 s without an accepted packet a restarted sender's first datagram is only
  // provisional (rejected as stale, not delivered); its second one (1..16 above) completes the
  // restart and becomes the new reference.
  SequenceFilter g(p);
  ASSERT_EQ(g.check(50000, 0), RejectReason::kNone);
  EXPECT_EQ(g.check(0, 600 * kMs), RejectReason::kStale);
  EXPECT_EQ(g.restarts(), 0u);
  EXPECT_EQ(g.newest(), 50000u);
  EXPECT_EQ(g.check(1, 601 * kMs), RejectReason::kNone);
  EXPECT_EQ(g.restarts(), 1u);
  EXPECT_EQ(g.newest(), 1u);
  EXPECT_EQ(g.lost(), 0u);  // the dropped first datagram is not counted as lost
  EXPECT_EQ(g.check(2, 602 * kMs), RejectReason::kNone);
  EXPECT_EQ(g.check(50001, 603 * kMs), RejectReason::kNone);  // forward: always newer
}

// The hazard: one replayed old datagram after a silence pulls the stream back to old data.
TEST(SequenceFilter, OneReplayedDatagramAfterSilenceIsRejected) {
  SequenceFilter::Params p;
  p.restart_timeout_ns = 500 * kMs;
  SequenceFilter f(p);
  for (std::uint32_t s = 1000; s < 1100; ++s) ASSERT_EQ(f.check(s, s * kMs), RejectReason::kNone);
  // 0.6 s of silence, then a recorded datagram from earlier in the run, replayed (twice: the
  // same number repeated is not a run either) ...
  EXPECT_EQ(f.check(1040, 1700 * kMs), RejectReason::kStale);
  EXPECT_EQ(f.check(1040, 1701 * kMs), RejectReason::kStale);
  EXPECT_EQ(f.restarts(), 0u);
  EXPECT_EQ(f.newest(), 1099u);
  // ... and the live sender resumes: accepted, the replay's run is forgotten.
  EXPECT_EQ(f.check(1100, 1702 * kMs), RejectReason::kNone);
  EXPECT_EQ(f.check(1041, 2400 * kMs), RejectReason::kStale);  // silence again, one more replay
  EXPECT_EQ(f.newest(), 1100u);
  // A stray backwards datagram before the silence does not complete a run with one after it:
  // the run must begin after the silence.
  SequenceFilter g(p);
  ASSERT_EQ(g.check(5000, 0), RejectReason::kNone);
  EXPECT_EQ(g.check(10, 1 * kMs), RejectReason::kStale);
  EXPECT_EQ(g.check(11, 900 * kMs), RejectReason::kStale);
  EXPECT_EQ(g.newest(), 5000u);
}

TEST(SequenceFilter, RestartWithoutSilenceNeedsAConsecutiveRun) {
  SequenceFilter::Params p;
  p.restart_timeout_ns = 500 * kMs;
  p.restart_run_length = 3;
  SequenceFilter f(p);
  ASSERT_EQ(f.check(9000, 0), RejectReason::kNone);
  // New sender counting 0, 1, 2 within 3 ms: the first two are stale, the third completes the run.
  EXPECT_EQ(f.check(0, 1 * kMs), RejectReason::kStale);
  EXPECT_EQ(f.check(1, 2 * kMs), RejectReason::kStale);
  EXPECT_EQ(f.check(2, 3 * kMs), RejectReason::kNone);
  EXPECT_EQ(f.restarts(), 1u);
  EXPECT_EQ(f.newest(), 2u);
  EXPECT_EQ(f.check(3, 4 * kMs), RejectReason::kNone);

  // Scattered old packets (not a consecutive run) never take over.
  SequenceFilter g(p);
  ASSERT_EQ(g.check(9000, 0), RejectReason::kNone);
  const std::uint32_t scattered[] = {10, 500, 20, 8000, 30, 100};
  for (std::uint32_t s : scattered) EXPECT_EQ(g.check(s, 1 * kMs), RejectReason::kStale) << s;
  EXPECT_EQ(g.restarts(), 0u);
  EXPECT_EQ(g.newest(), 9000u);
}

TEST(SequenceFilter, ResetForgetsTheStream) {
  SequenceFilter f;
  ASSERT_EQ(f.check(10, 0), RejectReason::kNone);
  f.reset();
  EXPECT_FALSE(f.has_accepted());
  EXPECT_EQ(f.check(3, 1), RejectReason::kNone);
}

// --- counters and side speeds -----------------------------------------------------------------

TEST(RejectCounters, CountsAndSummarises) {
  RejectCounters c;
  EXPECT_EQ(c.to_string(), "accepted 0, rejected 0");
  for (int i = 0; i < 5; ++i) c.add(RejectReason::kNone);
  c.add(RejectReason::kBadCrc);
  c.add(RejectReason::kBadCrc);
  c.add(RejectReason::kStale);
  EXPECT_EQ(c.accepted(), 5u);
  EXPECT_EQ(c.rejected(), 3u);
  EXPECT_EQ(c.received(), 8u);
  EXPECT_EQ(c[RejectReason::kBadCrc], 2u);
  EXPECT_EQ(c.to_string(), "accepted 5, rejected 3 (bad_crc 2, stale 1)");
  RejectCounters d;
  d.add(RejectReason::kForeignSender);
  d += c;
  EXPECT_EQ(d.to_string(), "accepted 5, rejected 4 (bad_crc 2, stale 1, foreign_sender 1)");
}

TEST(RejectReasonNames, AllDistinctAndSnakeCase) {
  std::vector<std::string> names;
  for (int i = 0; i < kNumRejectReasons; ++i) {
    const std::string n = to_string(static_cast<RejectReason>(i));
    EXPECT_NE(n, "unknown") << i;
    for (char ch : n) EXPECT_TRUE((ch >= 'a' && ch <= 'z') || ch == '_') << n;
    for (const auto& m : names) EXPECT_NE(m, n);
    names.push_back(n);
  }
  EXPECT_STREQ(to_string(CommandMode::kStop), "stop");
  EXPECT_STREQ(to_string(MessageType::kWheelSpeeds), "wheel_speeds");
}

TEST(SideSpeeds, MeansAndFrontRearDisagreement) {
  // FL, FR, RR, RL
  const SideSpeeds s = side_speeds(std::array<double, 4>{0.40, 0.70, 0.50, 0.44});
  EXPECT_DOUBLE_EQ(s.right_rad_s, 0.60);
  EXPECT_DOUBLE_EQ(s.left_rad_s, 0.42);
  EXPECT_NEAR(s.right_slip_rad_s, 0.20, 1e-15);
  EXPECT_NEAR(s.left_slip_rad_s, -0.04, 1e-15);
  EXPECT_NEAR(s.max_abs_slip_rad_s(), 0.20, 1e-15);
  WheelSpeedsMessage m;
  m.wheel_rad_s = {0.3, 0.3, 0.3, 0.3};
  const SideSpeeds t = side_speeds(m);
  EXPECT_DOUBLE_EQ(t.right_rad_s, 0.3);
  EXPECT_DOUBLE_EQ(t.max_abs_slip_rad_s(), 0.0);
}

TEST(Limits, IsValidNamesTheField) {
  Limits l;
  std::string err;
  EXPECT_TRUE(l.IsValid(&err));
  l.max_abs_wheel_speed_rad_s = 0.0;
  EXPECT_FALSE(l.IsValid(&err));
  EXPECT_NE(err.find("max_abs_wheel_speed_rad_s"), std::string::npos) << err;
  l = Limits();
  l.max_abs_position_m = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(l.IsValid(&err));
}

}  // namespace
}  // namespace protocol
}  // namespace skid
