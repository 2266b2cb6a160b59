// C entry points of c_side.c (the reference header compiled as C99).
#pragma once
#include <stddef.h>
#include <stdint.h>
#ifdef __cplusplus
extern "C" {
#endif
// The key of the signed vectors: bytes 0, 1, ..., 31 (kept identical in c_side.c, the C++ test
// and tests/codec/check_python.py).
#define C_SIDE_KEY_SIZE 32
// keyed: 0 authentication off, 1 on with the test key (libsodium computes the tag).
int c_decode(const uint8_t* b, size_t n, uint16_t expected, int keyed, uint8_t* re, size_t* re_n);
size_t c_encode_pose(uint32_t seq, uint64_t t_ns, const double v[3], uint64_t capture_ns,
                     double quality, int keyed, uint8_t* out);
size_t c_encode_wheel_speeds(uint32_t seq, uint64_t t_ns, const double w[4], uint64_t sample_ns,
                             int keyed, uint8_t* out);
size_t c_encode_wheel_command(uint32_t seq, uint64_t t_ns, double right, double left,
                              uint32_t mode, uint32_t pose_seq, uint32_t wheel_seq,
                              double trajectory_time_s, int keyed, uint8_t* out);
uint32_t c_crc32(const uint8_t* b, size_t n);
void c_filter_reset(void);
int c_filter_check(uint32_t seq, uint64_t now_ns);
#ifdef __cplusplus
}
#endif
