/* The reference C header compiled as C99 (-std=c99 -pedantic), wrapped for the C++ test. */
#include "c_side.h"

#include <sodium.h>

#include "skid_wire.h"

/* The integrator's tag function: libsodium's HMAC-SHA256, truncated to 16 bytes. */
static void sodium_tag(void* ctx, const uint8_t* data, size_t n, uint8_t out[16]) {
  crypto_auth_hmacsha256_state st;
  unsigned char mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_init(&st, (const unsigned char*)ctx, C_SIDE_KEY_SIZE);
  crypto_auth_hmacsha256_update(&st, data, n);
  crypto_auth_hmacsha256_final(&st, mac);
  memcpy(out, mac, 16);
}

static const skid_wire_auth* auth(int keyed) {
  static uint8_t key[C_SIDE_KEY_SIZE];
  static skid_wire_auth a;
  int i;
  if (!keyed) return NULL;
  for (i = 0; i < C_SIDE_KEY_SIZE; ++i) key[i] = (uint8_t)i;
  a.tag = sodium_tag;
  a.ctx = key;
  return &a;
}

int c_decode(const uint8_t* b, size_t n, uint16_t expected, int keyed, uint8_t* re, size_t* re_n) {
  skid_wire_limits l = skid_wire_default_limits();
  const skid_wire_auth* a = auth(keyed);
  int r;
  *re_n = 0;
  if (expected == SKID_WIRE_POSE) {
    skid_wire_pose m;
    r = skid_wire_decode_pose(b, n, &l, a, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_pose(&m, re, SKID_WIRE_MAX_SIZE, a);
  } else if (expected == SKID_WIRE_WHEEL_SPEEDS) {
    skid_wire_wheel_speeds m;
    r = skid_wire_decode_wheel_speeds(b, n, &l, a, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_wheel_speeds(&m, re, SKID_WIRE_MAX_SIZE, a);
  } else {
    skid_wire_wheel_command m;
    r = skid_wire_decode_wheel_command(b, n, &l, a, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_wheel_command(&m, re, SKID_WIRE_MAX_SIZE, a);
  }
  return r;
}

size_t c_encode_pose(uint32_t seq, uint64_t t_ns, const double v[3], uint64_t capture_ns,
                     double quality, int keyed, uint8_t* out) {
  skid_wire_pose m;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  m.x_m = v[0];
  m.y_m = v[1];
  m.alpha_rad = v[2];
  m.capture_time_ns = capture_ns;
  m.quality = quality;
  return skid_wire_encode_pose(&m, out, SKID_WIRE_MAX_SIZE, auth(keyed));
}

size_t c_encode_wheel_speeds(uint32_t seq, uint64_t t_ns, const double w[4], uint64_t sample_ns,
                             int keyed, uint8_t* out) {
  skid_wire_wheel_speeds m;
  int i;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  for (i = 0; i < 4; ++i) m.wheel_rad_s[i] = w[i];
  m.sample_time_ns = sample_ns;
  return skid_wire_encode_wheel_speeds(&m, out, SKID_WIRE_MAX_SIZE, auth(keyed));
}

size_t c_encode_wheel_command(uint32_t seq, uint64_t t_ns, double right, double left,
                              uint32_t mode, uint32_t pose_seq, uint32_t wheel_seq,
                              double trajectory_time_s, int keyed, uint8_t* out) {
  skid_wire_wheel_command m;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  m.right_rad_s = right;
  m.left_rad_s = left;
  m.mode = mode;
  m.pose_sequence = pose_seq;
  m.wheel_sequence = wheel_seq;
  m.trajectory_time_s = trajectory_time_s;
  return skid_wire_encode_wheel_command(&m, out, SKID_WIRE_MAX_SIZE, auth(keyed));
}

uint32_t c_crc32(const uint8_t* b, size_t n) { return skid_wire_crc32(b, n); }

static skid_wire_sequence_filter g_filter;
void c_filter_reset(void) { skid_wire_sequence_filter_init(&g_filter); }
int c_filter_check(uint32_t seq, uint64_t now_ns) {
  return skid_wire_sequence_check(&g_filter, seq, now_ns);
}
