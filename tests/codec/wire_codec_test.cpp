// The reference codecs (tools/codec/skid_wire.h in C99, tools/codec/skid_wire.py) against the C++
// codec on the same vectors, and the worked examples of docs/protocol.md byte for byte.
//   wire_codec_test            gtest: C header vs C++, document examples
//   wire_codec_test --dump     the vectors as text for tests/codec/check_python.py
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "c_side.h"
#include "skid/protocol.hpp"

namespace {
namespace p = skid::protocol;
using Bytes = std::vector<std::uint8_t>;

struct Vector {
  std::uint16_t expected;  // the socket's type
  Bytes bytes;
  int keyed = 0;           // the receiver's authentication: 0 off, 1 the test key (c_side.h)
};

// The test key of c_side.h: bytes 0, 1, ..., 31.
const p::AuthKey& test_key() {
  static const p::AuthKey k = [] {
    p::AuthKey key;
    for (std::size_t i = 0; i < C_SIDE_KEY_SIZE; ++i) key.bytes[i] = static_cast<std::uint8_t>(i);
    key.size = C_SIDE_KEY_SIZE;
    return key;
  }();
  return k;
}
const p::AuthKey* key_of(int keyed) { return keyed ? &test_key() : nullptr; }

p::RejectReason cpp_decode(std::uint16_t expected, const Bytes& b, Bytes* reencoded, int keyed = 0) {
  std::uint8_t out[p::kMaxMessageSize];
  std::size_t n = 0;
  p::RejectReason r;
  const p::AuthKey* k = key_of(keyed);
  if (expected == 1) {
    p::PoseMessage m;
    r = p::decode(b.data(), b.size(), &m, p::Limits(), k);
    if (r == p::RejectReason::kNone) n = p::encode(m, out, sizeof out, k);
  } else if (expected == 2) {
    p::WheelSpeedsMessage m;
    r = p::decode(b.data(), b.size(), &m, p::Limits(), k);
    if (r == p::RejectReason::kNone) n = p::encode(m, out, sizeof out, k);
  } else {
    p::WheelCommandMessage m;
    r = p::decode(b.data(), b.size(), &m, p::Limits(), k);
    if (r == p::RejectReason::kNone) n = p::encode(m, out, sizeof out, k);
  }
  if (reencoded) reencoded->assign(out, out + n);
  return r;
}

void put_u32(Bytes* b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) (*b)[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f64(Bytes* b, std::size_t at, double v) {
  std::uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 0; i < 8; ++i) (*b)[at + i] = static_cast<std::uint8_t>(bits >> (8 * i));
}
void fix_crc(Bytes* b) { put_u32(b, b->size() - 4, p::crc32(b->data(), b->size() - 4)); }

// Valid messages of every type and mode with random and boundary fields, then every rejection
// case built from them: truncation, extension, each header field, the CRC, NaN / inf in each
// f64 field, each limit, the mode, the wrong type for the socket, random bit flips.
std::vector<Vector> make_vectors() {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vector> valid;
  for (int i = 0; i < 40; ++i) {
    std::uint8_t buf[p::kMaxMessageSize];
    p::PoseMessage pm;
    pm.sequence = static_cast<std::uint32_t>(rng());
    pm.sender_time_ns = rng();
    pm.x_m = 9999.0 * u(rng);
    pm.y_m = 9999.0 * u(rng);
    pm.alpha_rad = 50.0 * u(rng);
    pm.capture_time_ns = rng();
    pm.quality = i == 0 ? 0.0 : i == 1 ? 1.0 : 0.5 + 0.5 * u(rng);
    valid.push_back({1, Bytes(buf, buf + p::encode(pm, buf, sizeof buf))});
    p::WheelSpeedsMessage wm;
    wm.sequence = static_cast<std::uint32_t>(rng());
    wm.sender_time_ns = rng();
    for (double& w : wm.wheel_rad_s) w = 49.9 * u(rng);
    wm.sample_time_ns = rng();
    valid.push_back({2, Bytes(buf, buf + p::encode(wm, buf, sizeof buf))});
    p::WheelCommandMessage cm;
    cm.sequence = static_cast<std::uint32_t>(rng());
    cm.sender_time_ns = rng();
    cm.right_rad_s = 49.9 * u(rng);
    cm.left_rad_s = i == 2 ? -0.0 : 49.9 * u(rng);
    cm.mode = static_cast<p::CommandMode>(1 + i % 3);
    cm.pose_sequence = static_cast<std::uint32_t>(rng());
    cm.wheel_sequence = static_cast<std::uint32_t>(rng());
    cm.trajectory_time_s = i == 3 ? 0.0 : 1e4 * (1.0 + u(rng));
    valid.push_back({3, Bytes(buf, buf + p::encode(cm, buf, sizeof buf))});
    if (i < 4) {  // signed copies, for a receiver with the test key
      valid.push_back({1, Bytes(buf, buf + p::encode(pm, buf, sizeof buf, &test_key())), 1});
      valid.push_back({2, Bytes(buf, buf + p::encode(wm, buf, sizeof buf, &test_key())), 1});
      valid.push_back({3, Bytes(buf, buf + p::encode(cm, buf, sizeof buf, &test_key())), 1});
    }
  }
  std::vector<Vector> all = valid;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Vector> bases;
  for (std::size_t k = 0; k < 6; ++k)
    for (std::size_t j = 0; j < 3; ++j) bases.push_back(valid[3 * k + j]);
  for (const Vector& v : valid)
    if (v.keyed) bases.push_back(v);
  for (const Vector& v : bases) {
    const std::size_t n = v.bytes.size();
    const int kd = v.keyed;
    all.push_back({v.expected, Bytes(), kd});
    all.push_back({v.expected, Bytes(v.bytes.begin(), v.bytes.begin() + 23), kd});
    all.push_back({v.expected, Bytes(v.bytes.begin(), v.bytes.begin() + 24), kd});
    all.push_back({v.expected, Bytes(v.bytes.begin(), v.bytes.end() - 1), kd});
    Bytes longer = v.bytes;
    longer.push_back(0);
    all.push_back({v.expected, longer, kd});
    all.push_back({v.expected, v.bytes, 1 - kd});  // signed vs unsigned receiver: bad_auth
    Bytes b = v.bytes;
    b[0] ^= 0x20;  // 's' instead of 'S'
    all.push_back({v.expected, b, kd});
    for (std::uint8_t version : {0, 1, 3}) {  // 1: unsupported_version (CRC right or not)
      b = v.bytes;
      b[4] = version;
      all.push_back({v.expected, b, kd});
      fix_crc(&b);
      all.push_back({v.expected, b, kd});
    }
    b = v.bytes;
    b[5] = 1;  // version 258
    fix_crc(&b);
    all.push_back({v.expected, b, kd});
    for (std::uint8_t t : {0, 4, 255}) {
      b = v.bytes;
      b[6] = t;
      fix_crc(&b);
      all.push_back({v.expected, b, kd});
    }
    for (std::uint8_t flags : {0x80, 0x40, 0x01}) {  // the tag flag toggled, other type bits
      b = v.bytes;
      b[7] ^= flags;
      fix_crc(&b);
      all.push_back({v.expected, b, kd});
    }
    for (std::uint16_t other = 1; other <= 3; ++other) {
      if (other != v.expected) all.push_back({other, v.bytes, kd});  // wrong socket
    }
    b = v.bytes;
    b[n - 1] ^= 0x80;
    all.push_back({v.expected, b, kd});
    b = v.bytes;
    b[n - 5] ^= 0x01;  // last payload (or tag) byte
    all.push_back({v.expected, b, kd});
    fix_crc(&b);
    all.push_back({v.expected, b, kd});
    // Every f64 field: NaN, +inf, -inf, and just beyond / at each limit.
    std::vector<std::size_t> f64_at;
    if (v.expected == 1) f64_at = {20, 28, 36, 52};  // 44: capture_time_ns is an integer
    if (v.expected == 2) f64_at = {20, 28, 36, 44};
    if (v.expected == 3) f64_at = {20, 28, 48};
    for (std::size_t at : f64_at) {
      for (double x : {nan, inf, -inf, 1e4, -1e4, 50.0, -50.0, 1.0000001, -1e-300, 1e300, -0.0}) {
        b = v.bytes;
        put_f64(&b, at, x);
        fix_crc(&b);
        all.push_back({v.expected, b, kd});  // signed: bad_auth (the tag covers the payload)
      }
    }
    if (v.expected == 3) {
      for (std::uint32_t mode : {0u, 1u, 2u, 3u, 4u, 0xFFFFFFFFu}) {
        b = v.bytes;
        put_u32(&b, 36, mode);
        fix_crc(&b);
        all.push_back({3, b, kd});
        put_f64(&b, 20, nan);  // non_finite is checked before the mode
        fix_crc(&b);
        all.push_back({3, b, kd});
      }
    }
    for (int flips = 0; flips < 10; ++flips) {
      b = v.bytes;
      b[rng() % n] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      all.push_back({v.expected, b, kd});
      fix_crc(&b);
      all.push_back({v.expected, b, kd});
    }
  }
  return all;
}

struct SeqEvent {
  bool reset;
  std::uint32_t seq;
  std::uint64_t now_ns;
};

// Forward steps, duplicates, stale packets, the wrap, d = -2^31 and +2^31 - 1, both restart
// rules (silence; runs, with duplicates and gaps inside), and a random walk.
std::vector<SeqEvent> make_sequence_events() {
  std::vector<SeqEvent> e;
  auto run = [&](std::initializer_list<std::pair<std::uint32_t, std::uint64_t>> xs) {
    e.push_back({true, 0, 0});
    for (const auto& x : xs) e.push_back({false, x.first, x.second});
  };
  const std::uint64_t ms = 1000000;
  run({{0, 0}, {1, ms}, {1, 2 * ms}, {3, 3 * ms}, {2, 4 * ms}});
  run({{0xFFFFFFFEu, 0}, {0xFFFFFFFFu, ms}, {0, 2 * ms}, {5, 3 * ms}});
  run({{100, 0}, {100u + 0x80000000u, ms}, {100, 2 * ms}, {100u + 0x7FFFFFFFu, 3 * ms}});
  run({{1000, 0}, {10, 500 * ms}, {11, 501 * ms}});                   // silence: run of 2
  run({{1000, 0}, {10, 600 * ms}, {10, 601 * ms}, {12, 700 * ms}});   // silence: one replay
  run({{1000, 0}, {10, ms}, {11, 600 * ms}, {12, 601 * ms}});  // run begun before the silence
  run({{1000, 0}, {10, 499 * ms}, {11, 500 * ms}, {12, 501 * ms}});   // run of 3
  run({{1000, 0}, {10, ms}, {10, 2 * ms}, {11, 3 * ms}, {12, 4 * ms}});  // repeat inside a run
  run({{1000, 0}, {10, ms}, {1000, 2 * ms}, {11, 3 * ms}, {12, 4 * ms}});  // duplicate of newest
  run({{1000, 0}, {10, ms}, {27, 2 * ms}, {44, 3 * ms}, {45, 4 * ms}});  // step 17 breaks a run
  run({{1000, 0}, {10, ms}, {1001, 2 * ms}, {11, 3 * ms}, {12, 4 * ms}});  // forward clears it
  std::mt19937_64 rng(7);
  e.push_back({true, 0, 0});
  std::uint32_t s = 5;
  std::uint64_t t = 0;
  for (int i = 0; i < 4000; ++i) {
    const int k = static_cast<int>(rng() % 10);
    if (k < 5) s += 1;
    else if (k == 5) s += static_cast<std::uint32_t>(rng() % 40);
    else if (k == 6) s -= static_cast<std::uint32_t>(rng() % 40);
    else if (k == 7) s = static_cast<std::uint32_t>(rng());
    t += (rng() % 20 == 0) ? 600 * ms : rng() % (2 * ms);
    e.push_back({false, s, t});
  }
  return e;
}

std::string hex(const Bytes& b) {
  std::string s;
  char t[3];
  for (std::uint8_t x : b) {
    std::snprintf(t, sizeof t, "%02x", x);
    s += t;
  }
  return s;
}

TEST(WireCodec, CHeaderDecodesLikeCpp) {
  const auto vectors = make_vectors();
  std::map<int, int> reasons;
  for (const Vector& v : vectors) {
    Bytes cpp_re;
    const int r_cpp = static_cast<int>(cpp_decode(v.expected, v.bytes, &cpp_re, v.keyed));
    std::uint8_t c_re[p::kMaxMessageSize];
    std::size_t c_n = 0;
    const int r_c = c_decode(v.bytes.data(), v.bytes.size(), v.expected, v.keyed, c_re, &c_n);
    ++reasons[r_cpp];
    ASSERT_EQ(r_c, r_cpp) << "type " << v.expected << " keyed " << v.keyed << " bytes " << hex(v.bytes);
    if (r_cpp == 0) {
      EXPECT_EQ(cpp_re, v.bytes);
      EXPECT_EQ(Bytes(c_re, c_re + c_n), v.bytes);
    }
  }
  // Every decode() reason occurs (the vectors do test each rule).
  for (p::RejectReason r : {p::RejectReason::kNone, p::RejectReason::kWrongSize,
                            p::RejectReason::kBadMagic, p::RejectReason::kBadVersion,
                            p::RejectReason::kBadType, p::RejectReason::kBadCrc,
                            p::RejectReason::kNonFinite, p::RejectReason::kOutOfRange,
                            p::RejectReason::kUnsupportedVersion, p::RejectReason::kBadAuth}) {
    EXPECT_GT(reasons[static_cast<int>(r)], 0) << p::to_string(r);
  }
}

TEST(WireCodec, CHeaderEncodesLikeCpp) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 400; ++i) {
    const int keyed = i % 2;
    const p::AuthKey* k = key_of(keyed);
    const std::size_t tag = keyed ? p::kAuthTagSize : 0;
    std::uint8_t a[p::kMaxMessageSize], b[p::kMaxMessageSize];
    const double v[4] = {std::ldexp(static_cast<double>(rng()), -40), -1.5, 3.25e-7, 0.75};
    const std::uint32_t seq = static_cast<std::uint32_t>(rng());
    const std::uint64_t t = rng(), t2 = rng();
    p::PoseMessage pm{seq, t, v[0], v[1], v[2], t2, v[3]};
    ASSERT_EQ(c_encode_pose(seq, t, v, t2, v[3], keyed, a), p::encode(pm, b, sizeof b, k));
    ASSERT_EQ(0, std::memcmp(a, b, p::kPoseSize + tag));
    p::WheelSpeedsMessage wm{seq, t, {v[0], v[1], v[2], v[3]}, t2};
    ASSERT_EQ(c_encode_wheel_speeds(seq, t, v, t2, keyed, a), p::encode(wm, b, sizeof b, k));
    ASSERT_EQ(0, std::memcmp(a, b, p::kWheelSpeedsSize + tag));
    p::WheelCommandMessage cm{seq, t, v[0], v[1], p::CommandMode::kRun, 7u, seq ^ 5u, v[3] * i};
    ASSERT_EQ(c_encode_wheel_command(seq, t, v[0], v[1], 1, 7u, seq ^ 5u, v[3] * i, keyed, a),
              p::encode(cm, b, sizeof b, k));
    ASSERT_EQ(0, std::memcmp(a, b, p::kWheelCommandSize + tag));
  }
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(c_crc32(check, 9), 0xCBF43926u);
  EXPECT_EQ(p::crc32(check, 9), 0xCBF43926u);
}

TEST(WireCodec, CSequenceFilterJudgesLikeCpp) {
  p::SequenceFilter f;
  int accepted = 0, stale = 0, restarts_seen = 0;
  for (const SeqEvent& e : make_sequence_events()) {
    if (e.reset) {
      f.reset();
      c_filter_reset();
      continue;
    }
    const std::uint64_t before = f.restarts();
    const int r = static_cast<int>(f.check(e.seq, e.now_ns));
    ASSERT_EQ(c_filter_check(e.seq, e.now_ns), r) << "seq " << e.seq << " at " << e.now_ns;
    accepted += r == 0;
    stale += r == static_cast<int>(p::RejectReason::kStale);
    restarts_seen += f.restarts() != before;
  }
  EXPECT_GT(accepted, 0);
  EXPECT_GT(stale, 0);
  EXPECT_GT(restarts_seen, 2);
}

// The run examples in docs/protocol.md ("Sequence numbers"), newest accepted 1000.
TEST(WireCodec, DocumentRunExamples) {
  const char* kS = "stale";
  const struct {
    std::vector<std::uint32_t> seqs;
    std::vector<std::string> verdicts;
  } cases[] = {{{10, 1000, 11, 12}, {kS, "duplicate", kS, "none"}},
               {{10, 10, 11, 12}, {kS, kS, kS, "none"}},
               {{10, 27, 44, 45}, {kS, kS, kS, kS}}};
  for (const auto& c : cases) {
    p::SequenceFilter f;
    ASSERT_EQ(f.check(1000, 0), p::RejectReason::kNone);
    for (std::size_t i = 0; i < c.seqs.size(); ++i) {
      EXPECT_EQ(p::to_string(f.check(c.seqs[i], (i + 1) * 1000000u)), c.verdicts[i])
          << "datagram " << i << " (" << c.seqs[i] << ")";
    }
  }
  p::SequenceFilter f;  // d = -2^31 is backwards: stale
  ASSERT_EQ(f.check(5, 0), p::RejectReason::kNone);
  EXPECT_EQ(f.check(5u + 0x80000000u, 1), p::RejectReason::kStale);
  EXPECT_EQ(f.check(4u + 0x80000000u, 2), p::RejectReason::kNone);  // d = 2^31 - 1: newer
}

// --- docs/protocol.md: every ```hex block after a <!-- wire-example ... --> line ------------------
struct DocExample {
  std::map<std::string, std::string> fields;
  Bytes bytes;
  int line;
};

std::vector<DocExample> doc_examples() {
  std::ifstream in(std::string(SKID_SOURCE_DIR) + "/docs/protocol.md");
  std::vector<DocExample> out;
  std::string line;
  int n = 0;
  DocExample cur;
  enum { kText, kWantBlock, kBlock } state = kText;
  while (std::getline(in, line)) {
    ++n;
    if (state == kText && line.rfind("<!-- wire-example:", 0) == 0) {
      cur = DocExample();
      cur.line = n;
      std::istringstream ss(line.substr(18));
      std::string kv;
      while (ss >> kv) {
        const auto eq = kv.find('=');
        if (eq != std::string::npos) cur.fields[kv.substr(0, eq)] = kv.substr(eq + 1);
      }
      state = kWantBlock;
    } else if (state == kWantBlock && line == "```hex") {
      state = kBlock;
    } else if (state == kBlock && line == "```") {
      out.push_back(cur);
      state = kText;
    } else if (state == kBlock) {
      std::istringstream ss(line);
      std::string byte;
      while (ss >> byte) cur.bytes.push_back(static_cast<std::uint8_t>(std::stoul(byte, nullptr, 16)));
    }
  }
  return out;
}

double num(const std::map<std::string, std::string>& f, const char* k) {
  return std::stod(f.at(k));
}
std::uint64_t u64(const std::map<std::string, std::string>& f, const char* k) {
  return std::stoull(f.at(k), nullptr, 0);
}

TEST(WireCodec, DocumentExamplesDecodeByteForByte) {
  const auto examples = doc_examples();
  ASSERT_GE(examples.size(), 6u) << "docs/protocol.md lost its worked examples";
  for (const DocExample& ex : examples) {
    SCOPED_TRACE("docs/protocol.md:" + std::to_string(ex.line));
    const auto& f = ex.fields;
    const std::string type = f.at("type");
    const std::uint16_t t = type == "pose" ? 1 : type == "wheel_speeds" ? 2 : 3;
    Bytes re;
    // key=test: the receiver has the test key of c_side.h (bytes 00 01 .. 1F).
    const int keyed = f.count("key") ? 1 : 0;
    const p::RejectReason r = cpp_decode(t, ex.bytes, &re, keyed);
    EXPECT_STREQ(p::to_string(r), f.at("expect").c_str());
    std::uint8_t c_re[p::kMaxMessageSize];
    std::size_t c_n = 0;
    EXPECT_EQ(c_decode(ex.bytes.data(), ex.bytes.size(), t, keyed, c_re, &c_n), static_cast<int>(r));
    if (f.count("crc")) {
      ASSERT_GE(ex.bytes.size(), 4u);
      const std::uint32_t crc = static_cast<std::uint32_t>(u64(f, "crc"));
      EXPECT_EQ(p::crc32(ex.bytes.data(), ex.bytes.size() - 4), crc) << "the CRC named in the text";
    }
    if (r != p::RejectReason::kNone) continue;
    // The fields in the text encode to exactly these bytes.
    std::uint8_t buf[p::kMaxMessageSize];
    std::size_t size = 0;
    const p::AuthKey* k = key_of(keyed);
    const auto seq = static_cast<std::uint32_t>(u64(f, "sequence"));
    const std::uint64_t ts = u64(f, "sender_time_ns");
    if (t == 1) {
      p::PoseMessage m{seq, ts, num(f, "x_m"), num(f, "y_m"), num(f, "alpha_rad"),
                       u64(f, "capture_time_ns"), num(f, "quality")};
      size = p::encode(m, buf, sizeof buf, k);
    } else if (t == 2) {
      p::WheelSpeedsMessage m{seq, ts, {num(f, "fl"), num(f, "fr"), num(f, "rr"), num(f, "rl")},
                              u64(f, "sample_time_ns")};
      size = p::encode(m, buf, sizeof buf, k);
    } else {
      p::WheelCommandMessage m{seq, ts, num(f, "right_rad_s"), num(f, "left_rad_s"),
                               static_cast<p::CommandMode>(u64(f, "mode")),
                               static_cast<std::uint32_t>(u64(f, "pose_sequence")),
                               static_cast<std::uint32_t>(u64(f, "wheel_sequence")),
                               num(f, "trajectory_time_s")};
      size = p::encode(m, buf, sizeof buf, k);
    }
    EXPECT_EQ(Bytes(buf, buf + size), ex.bytes);
  }
}

int dump() {
  for (const Vector& v : make_vectors()) {
    std::printf("D %u %s %s %d\n", v.expected, v.bytes.empty() ? "-" : hex(v.bytes).c_str(),
                p::to_string(cpp_decode(v.expected, v.bytes, nullptr, v.keyed)), v.keyed);
  }
  p::SequenceFilter f;
  for (const SeqEvent& e : make_sequence_events()) {
    if (e.reset) {
      f.reset();
      std::printf("R\n");
      continue;
    }
    const p::RejectReason r = f.check(e.seq, e.now_ns);
    std::printf("S %u %llu %s %llu %llu\n", e.seq, static_cast<unsigned long long>(e.now_ns),
                p::to_string(r), static_cast<unsigned long long>(f.lost()),
                static_cast<unsigned long long>(f.restarts()));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--dump") return dump();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
