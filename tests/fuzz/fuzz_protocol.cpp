// libFuzzer target: datagram decoder + sequence filter (src/protocol.cpp), differential against
// the reference C codec (tools/codec/skid_wire.h). Input: records of [len u8][time step u8]
// [len bytes]; each record is one datagram received time-step ms after the previous one, judged
// by every typed decoder without a key and with the test key (bytes 0..31; signed seeds from
// make_corpus.py), and by one sequence filter per stream.
// Aborts (a finding) when: the C++ and C codecs disagree on a verdict, an accepted datagram does
// not re-encode to the same bytes, or the filter's counters go backwards.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "skid/protocol.hpp"
#include "skid_wire.h"

namespace {
namespace p = skid::protocol;

const p::AuthKey& test_key() {
  static const p::AuthKey k = [] {
    p::AuthKey key;
    for (std::size_t i = 0; i < 32; ++i) key.bytes[i] = static_cast<std::uint8_t>(i);
    key.size = 32;
    return key;
  }();
  return k;
}
// The C codec's tag function, on the C++ HMAC (the C header leaves the HMAC to its caller).
void c_tag(void*, const std::uint8_t* data, std::size_t n, std::uint8_t out[16]) {
  p::auth_tag(test_key(), data, n, out);
}
const skid_wire_auth kCAuth = {c_tag, nullptr};

template <typename Msg>
p::RejectReason typed(const std::uint8_t* b, std::size_t n, Msg* m, const p::AuthKey* key) {
  const p::RejectReason r = p::decode(b, n, m, p::Limits(), key);
  if (r == p::RejectReason::kNone) {
    std::uint8_t re[p::kMaxMessageSize];
    if (p::encode(*m, re, sizeof re, key) != n || std::memcmp(re, b, n) != 0) std::abort();
  }
  return r;
}

void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  p::SequenceFilter filters[3];
  skid_wire_sequence_filter c_filters[3];
  for (auto& f : c_filters) skid_wire_sequence_filter_init(&f);
  const skid_wire_limits limits = skid_wire_default_limits();
  std::uint64_t now_ns = 0;
  std::size_t i = 0;
  while (i + 2 <= size) {
    const std::size_t len = data[i];
    now_ns += static_cast<std::uint64_t>(data[i + 1]) * 4000000u;  // 0..1 s: both restart rules
    i += 2;
    const std::size_t n = len < size - i ? len : size - i;
    // A copy of exactly n bytes: reading past it is an ASan report.
    std::uint8_t* b = static_cast<std::uint8_t*>(std::malloc(n ? n : 1));
    if (n) std::memcpy(b, data + i, n);
    i += n;

    p::Header h, hk;
    const p::RejectReason rh = p::decode_header(b, n, &h);
    const p::RejectReason rhk = p::decode_header(b, n, &hk, &test_key());
    skid_wire_header ch;
    check(static_cast<int>(rh) == skid_wire_decode_header(b, n, nullptr, &ch));
    check(static_cast<int>(rhk) == skid_wire_decode_header(b, n, &kCAuth, &ch));
    check(rh != p::RejectReason::kNone || rhk != p::RejectReason::kNone);  // never both
    p::PoseMessage pm;
    p::WheelSpeedsMessage wm;
    p::WheelCommandMessage cm;
    skid_wire_pose cpm;
    skid_wire_wheel_speeds cwm;
    skid_wire_wheel_command ccm;
    const p::RejectReason r[3] = {typed(b, n, &pm, nullptr), typed(b, n, &wm, nullptr),
                                  typed(b, n, &cm, nullptr)};
    check(static_cast<int>(r[0]) == skid_wire_decode_pose(b, n, &limits, nullptr, &cpm));
    check(static_cast<int>(r[1]) == skid_wire_decode_wheel_speeds(b, n, &limits, nullptr, &cwm));
    check(static_cast<int>(r[2]) == skid_wire_decode_wheel_command(b, n, &limits, nullptr, &ccm));
    const p::RejectReason rk[3] = {typed(b, n, &pm, &test_key()), typed(b, n, &wm, &test_key()),
                                   typed(b, n, &cm, &test_key())};
    check(static_cast<int>(rk[0]) == skid_wire_decode_pose(b, n, &limits, &kCAuth, &cpm));
    check(static_cast<int>(rk[1]) == skid_wire_decode_wheel_speeds(b, n, &limits, &kCAuth, &cwm));
    check(static_cast<int>(rk[2]) == skid_wire_decode_wheel_command(b, n, &limits, &kCAuth, &ccm));
    for (int t = 0; t < 3; ++t) {
      if (r[t] != p::RejectReason::kNone) continue;
      check(rh == p::RejectReason::kNone && static_cast<int>(h.type) == t + 1);
      const std::uint64_t lost = filters[t].lost(), restarts = filters[t].restarts();
      const p::RejectReason s = filters[t].check(h.sequence, now_ns);
      check(static_cast<int>(s) == skid_wire_sequence_check(&c_filters[t], h.sequence, now_ns));
      check(filters[t].lost() >= lost && filters[t].restarts() >= restarts);
      check(s != p::RejectReason::kNone || filters[t].newest() == h.sequence);
    }
    std::free(b);
  }
  return 0;
}
