/* The reference C header compiled as C99 (-std=c99 -pedantic), wrapped for the C++ test. */
#include "c_side.h"

#include "skid_wire.h"

int c_decode(const uint8_t* b, size_t n, uint16_t expected, uint8_t* re, size_t* re_n) {
  skid_wire_limits l = skid_wire_default_limits();
  int r;
  *re_n = 0;
  if (expected == SKID_WIRE_POSE) {
    skid_wire_pose m;
    r = skid_wire_decode_pose(b, n, &l, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_pose(&m, re, SKID_WIRE_MAX_SIZE);
  } else if (expected == SKID_WIRE_WHEEL_SPEEDS) {
    skid_wire_wheel_speeds m;
    r = skid_wire_decode_wheel_speeds(b, n, &l, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_wheel_speeds(&m, re, SKID_WIRE_MAX_SIZE);
  } else {
    skid_wire_wheel_command m;
    r = skid_wire_decode_wheel_command(b, n, &l, &m);
    if (r == SKID_WIRE_OK) *re_n = skid_wire_encode_wheel_command(&m, re, SKID_WIRE_MAX_SIZE);
  }
  return r;
}

size_t c_encode_pose(uint32_t seq, uint64_t t_ns, const double v[3], uint64_t capture_ns,
                     double quality, uint8_t* out) {
  skid_wire_pose m;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  m.x_m = v[0];
  m.y_m = v[1];
  m.alpha_rad = v[2];
  m.capture_time_ns = capture_ns;
  m.quality = quality;
  return skid_wire_encode_pose(&m, out, SKID_WIRE_MAX_SIZE);
}

size_t c_encode_wheel_speeds(uint32_t seq, uint64_t t_ns, const double w[4], uint64_t sample_ns,
                             uint8_t* out) {
  skid_wire_wheel_speeds m;
  int i;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  for (i = 0; i < 4; ++i) m.wheel_rad_s[i] = w[i];
  m.sample_time_ns = sample_ns;
  return skid_wire_encode_wheel_speeds(&m, out, SKID_WIRE_MAX_SIZE);
}

size_t c_encode_wheel_command(uint32_t seq, uint64_t t_ns, double right, double left,
                              uint32_t mode, uint32_t pose_seq, uint32_t wheel_seq,
                              uint8_t* out) {
  skid_wire_wheel_command m;
  m.sequence = seq;
  m.sender_time_ns = t_ns;
  m.right_rad_s = right;
  m.left_rad_s = left;
  m.mode = mode;
  m.pose_sequence = pose_seq;
  m.wheel_sequence = wheel_seq;
  return skid_wire_encode_wheel_command(&m, out, SKID_WIRE_MAX_SIZE);
}

uint32_t c_crc32(const uint8_t* b, size_t n) { return skid_wire_crc32(b, n); }

static skid_wire_sequence_filter g_filter;
void c_filter_reset(void) { skid_wire_sequence_filter_init(&g_filter); }
int c_filter_check(uint32_t seq, uint64_t now_ns) {
  return skid_wire_sequence_check(&g_filter, seq, now_ns);
}
