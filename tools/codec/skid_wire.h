/* skid_wire.h: dependency-free reference codec of the skid-nmpc wire protocol, version 2
 * (docs/protocol.md is the specification; this header follows it section by section).
 *
 * Authentication (optional, docs/protocol.md "Authentication"): the header has no SHA-256 of its
 * own; the caller passes a skid_wire_auth whose function computes the 16-byte truncated
 * HMAC-SHA256 tag (e.g. with libsodium's crypto_auth_hmacsha256_*). NULL means authentication
 * off: nothing is signed and a datagram that carries a tag is rejected (bad_auth).
 *
 * C99, header only, no allocation, no I/O, no clocks, no global state: one copy for a gateway
 * next to the low-level controller, a VSLAM bridge or a test harness. Include it in any number
 * of translation units (every function is static inline). Needs <math.h> (isfinite, fabs):
 * link with -lm where the platform wants it.
 *
 * Checked against the C++ codec (src/protocol.cpp) byte for byte by the ctest test
 * wire_codec_c (tests/codec/). */
#ifndef SKID_WIRE_H
#define SKID_WIRE_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SKID_WIRE_MAGIC 0x44494B53u /* bytes 'S' 'K' 'I' 'D' */
#define SKID_WIRE_VERSION 2u
#define SKID_WIRE_VERSION_1 1u /* rejected as unsupported_version */
#define SKID_WIRE_AUTH_FLAG 0x8000u /* type bit 15: a tag follows the payload */
#define SKID_WIRE_TAG_SIZE 16u
#define SKID_WIRE_HEADER_SIZE 20u
#define SKID_WIRE_CRC_SIZE 4u
#define SKID_WIRE_POSE_SIZE 64u
#define SKID_WIRE_WHEEL_SPEEDS_SIZE 64u
#define SKID_WIRE_WHEEL_COMMAND_SIZE 60u
#define SKID_WIRE_MAX_SIZE 80u /* 64 + tag */

enum skid_wire_type {
  SKID_WIRE_POSE = 1,
  SKID_WIRE_WHEEL_SPEEDS = 2,
  SKID_WIRE_WHEEL_COMMAND = 3
};

enum skid_wire_mode { SKID_WIRE_RUN = 1, SKID_WIRE_HOLD = 2, SKID_WIRE_STOP = 3 };

/* Reject reasons, same numbers and names as skid::protocol::RejectReason. */
enum skid_wire_reject {
  SKID_WIRE_OK = 0,
  SKID_WIRE_WRONG_SIZE = 1,
  SKID_WIRE_BAD_MAGIC = 2,
  SKID_WIRE_BAD_VERSION = 3,
  SKID_WIRE_BAD_TYPE = 4,
  SKID_WIRE_BAD_CRC = 5,
  SKID_WIRE_NON_FINITE = 6,
  SKID_WIRE_OUT_OF_RANGE = 7,
  SKID_WIRE_STALE = 8,
  SKID_WIRE_DUPLICATE = 9,
  SKID_WIRE_FOREIGN_SENDER = 10, /* socket layer */
  SKID_WIRE_UNSUPPORTED_VERSION = 11,
  SKID_WIRE_BAD_AUTH = 12
};

static inline const char* skid_wire_reject_name(int r) {
  static const char* const names[] = {"none",     "wrong_size",   "bad_magic", "bad_version",
                                      "bad_type", "bad_crc",      "non_finite", "out_of_range",
                                      "stale",    "duplicate",    "foreign_sender",
                                      "unsupported_version", "bad_auth"};
  return (r >= 0 && r <= 12) ? names[r] : "unknown";
}

typedef struct {
  uint32_t magic, sequence;
  uint16_t version, type; /* type without the tag flag */
  uint64_t sender_time_ns;
  int authenticated;
} skid_wire_header;

/* Authentication: tag(ctx, data, n, out) writes the first 16 bytes of HMAC-SHA256(key, data). */
typedef struct {
  void (*tag)(void* ctx, const uint8_t* data, size_t n, uint8_t out[16]);
  void* ctx;
} skid_wire_auth;

typedef struct {
  uint32_t sequence;
  uint64_t sender_time_ns;
  double x_m, y_m, alpha_rad;
  uint64_t capture_time_ns;
  double quality;
} skid_wire_pose;

typedef struct {
  uint32_t sequence;
  uint64_t sender_time_ns;
  double wheel_rad_s[4]; /* FL, FR, RR, RL */
  uint64_t sample_time_ns;
} skid_wire_wheel_speeds;

typedef struct {
  uint32_t sequence;
  uint64_t sender_time_ns;
  double right_rad_s, left_rad_s;
  uint32_t mode; /* enum skid_wire_mode */
  uint32_t pose_sequence, wheel_sequence;
  double trajectory_time_s; /* the daemon's trajectory time of the command, >= 0 */
} skid_wire_wheel_command;

/* Plausibility limits (strict: accepted when |value| < limit); the daemon's defaults. */
typedef struct {
  double max_abs_position_m, max_abs_heading_rad, max_abs_wheel_speed_rad_s,
      max_abs_command_rad_s;
} skid_wire_limits;

static inline skid_wire_limits skid_wire_default_limits(void) {
  skid_wire_limits l;
  l.max_abs_position_m = 1e4;
  l.max_abs_heading_rad = 1e4;
  l.max_abs_wheel_speed_rad_s = 50.0;
  l.max_abs_command_rad_s = 50.0;
  return l;
}

/* --- CRC-32/IEEE (reflected 0xEDB88320, init and final xor 0xFFFFFFFF) ------------------ */
static inline uint32_t skid_wire_crc32(const uint8_t* data, size_t length) {
  uint32_t c = 0xFFFFFFFFu;
  size_t i;
  int k;
  for (i = 0; i < length; ++i) {
    c ^= data[i];
    for (k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
  }
  return c ^ 0xFFFFFFFFu;
}

/* --- little-endian primitives ---------------------------------------------------------- */
static inline void skid_wire_put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
}
static inline void skid_wire_put_u32(uint8_t* p, uint32_t v) {
  int i;
  for (i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static inline void skid_wire_put_u64(uint8_t* p, uint64_t v) {
  int i;
  for (i = 0; i < 8; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static inline void skid_wire_put_f64(uint8_t* p, double v) {
  uint64_t bits;
  memcpy(&bits, &v, sizeof bits);
  skid_wire_put_u64(p, bits);
}
static inline uint16_t skid_wire_get_u16(const uint8_t* p) {
  return (uint16_t)(p[0] | (p[1] << 8));
}
static inline uint32_t skid_wire_get_u32(const uint8_t* p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static inline uint64_t skid_wire_get_u64(const uint8_t* p) {
  return (uint64_t)skid_wire_get_u32(p) | ((uint64_t)skid_wire_get_u32(p + 4) << 32);
}
static inline double skid_wire_get_f64(const uint8_t* p) {
  uint64_t bits = skid_wire_get_u64(p);
  double v;
  memcpy(&v, &bits, sizeof v);
  return v;
}

static inline size_t skid_wire_message_size(uint16_t type) {
  return type == SKID_WIRE_POSE            ? SKID_WIRE_POSE_SIZE
         : type == SKID_WIRE_WHEEL_SPEEDS  ? SKID_WIRE_WHEEL_SPEEDS_SIZE
         : type == SKID_WIRE_WHEEL_COMMAND ? SKID_WIRE_WHEEL_COMMAND_SIZE
                                           : 0u;
}

/* --- encode: returns the size written, 0 when capacity is too small ------------------- */
static inline uint8_t* skid_wire_put_header(uint8_t* p, uint16_t type, uint32_t seq,
                                            uint64_t sender_time_ns, const skid_wire_auth* a) {
  skid_wire_put_u32(p, SKID_WIRE_MAGIC);
  skid_wire_put_u16(p + 4, (uint16_t)SKID_WIRE_VERSION);
  skid_wire_put_u16(p + 6, (uint16_t)(type | (a ? SKID_WIRE_AUTH_FLAG : 0u)));
  skid_wire_put_u32(p + 8, seq);
  skid_wire_put_u64(p + 12, sender_time_ns);
  return p + SKID_WIRE_HEADER_SIZE;
}
/* After header and payload (body bytes): the tag when signing, then the CRC; the size. */
static inline size_t skid_wire_finish(uint8_t* buffer, size_t body, const skid_wire_auth* a) {
  if (a) {
    a->tag(a->ctx, buffer, body, buffer + body);
    body += SKID_WIRE_TAG_SIZE;
  }
  skid_wire_put_u32(buffer + body, skid_wire_crc32(buffer, body));
  return body + SKID_WIRE_CRC_SIZE;
}
#define SKID_WIRE_SIZE_WITH(size, a) ((size) + ((a) ? SKID_WIRE_TAG_SIZE : 0u))

static inline size_t skid_wire_encode_pose(const skid_wire_pose* m, uint8_t* buffer,
                                           size_t capacity, const skid_wire_auth* a) {
  uint8_t* p;
  if (!buffer || capacity < SKID_WIRE_SIZE_WITH(SKID_WIRE_POSE_SIZE, a)) return 0;
  p = skid_wire_put_header(buffer, SKID_WIRE_POSE, m->sequence, m->sender_time_ns, a);
  skid_wire_put_f64(p + 0, m->x_m);
  skid_wire_put_f64(p + 8, m->y_m);
  skid_wire_put_f64(p + 16, m->alpha_rad);
  skid_wire_put_u64(p + 24, m->capture_time_ns);
  skid_wire_put_f64(p + 32, m->quality);
  return skid_wire_finish(buffer, SKID_WIRE_POSE_SIZE - SKID_WIRE_CRC_SIZE, a);
}

static inline size_t skid_wire_encode_wheel_speeds(const skid_wire_wheel_speeds* m,
                                                   uint8_t* buffer, size_t capacity,
                                                   const skid_wire_auth* a) {
  uint8_t* p;
  int i;
  if (!buffer || capacity < SKID_WIRE_SIZE_WITH(SKID_WIRE_WHEEL_SPEEDS_SIZE, a)) return 0;
  p = skid_wire_put_header(buffer, SKID_WIRE_WHEEL_SPEEDS, m->sequence, m->sender_time_ns, a);
  for (i = 0; i < 4; ++i) skid_wire_put_f64(p + 8 * i, m->wheel_rad_s[i]);
  skid_wire_put_u64(p + 32, m->sample_time_ns);
  return skid_wire_finish(buffer, SKID_WIRE_WHEEL_SPEEDS_SIZE - SKID_WIRE_CRC_SIZE, a);
}

static inline size_t skid_wire_encode_wheel_command(const skid_wire_wheel_command* m,
                                                    uint8_t* buffer, size_t capacity,
                                                    const skid_wire_auth* a) {
  uint8_t* p;
  if (!buffer || capacity < SKID_WIRE_SIZE_WITH(SKID_WIRE_WHEEL_COMMAND_SIZE, a)) return 0;
  p = skid_wire_put_header(buffer, SKID_WIRE_WHEEL_COMMAND, m->sequence, m->sender_time_ns, a);
  skid_wire_put_f64(p + 0, m->right_rad_s);
  skid_wire_put_f64(p + 8, m->left_rad_s);
  skid_wire_put_u32(p + 16, m->mode);
  skid_wire_put_u32(p + 20, m->pose_sequence);
  skid_wire_put_u32(p + 24, m->wheel_sequence);
  skid_wire_put_f64(p + 28, m->trajectory_time_s);
  return skid_wire_finish(buffer, SKID_WIRE_WHEEL_COMMAND_SIZE - SKID_WIRE_CRC_SIZE, a);
}

/* --- decode, in the normative order of docs/protocol.md -------------------------------- */
/* 1 length >= 24, 2 magic, 3 version (1: unsupported_version), 4 known type, 5 length ==
 * size(type) (+ 16 with the tag flag), 6 CRC, 7 authentication (a: NULL = off). */
static inline int skid_wire_decode_header(const uint8_t* b, size_t length,
                                          const skid_wire_auth* a, skid_wire_header* h) {
  uint16_t version, type;
  int tagged;
  size_t body;
  if (!b || length < SKID_WIRE_HEADER_SIZE + SKID_WIRE_CRC_SIZE) return SKID_WIRE_WRONG_SIZE;
  if (skid_wire_get_u32(b) != SKID_WIRE_MAGIC) return SKID_WIRE_BAD_MAGIC;
  version = skid_wire_get_u16(b + 4);
  if (version == SKID_WIRE_VERSION_1) return SKID_WIRE_UNSUPPORTED_VERSION;
  if (version != SKID_WIRE_VERSION) return SKID_WIRE_BAD_VERSION;
  type = skid_wire_get_u16(b + 6);
  tagged = (type & SKID_WIRE_AUTH_FLAG) != 0;
  type = (uint16_t)(type & ~SKID_WIRE_AUTH_FLAG);
  if (skid_wire_message_size(type) == 0) return SKID_WIRE_BAD_TYPE;
  body = skid_wire_message_size(type) - SKID_WIRE_CRC_SIZE + (tagged ? SKID_WIRE_TAG_SIZE : 0u);
  if (length != body + SKID_WIRE_CRC_SIZE) return SKID_WIRE_WRONG_SIZE;
  if (skid_wire_get_u32(b + body) != skid_wire_crc32(b, body)) return SKID_WIRE_BAD_CRC;
  if (tagged != (a != NULL)) return SKID_WIRE_BAD_AUTH;
  if (tagged) {
    uint8_t tag[SKID_WIRE_TAG_SIZE], diff = 0;
    size_t i;
    a->tag(a->ctx, b, body - SKID_WIRE_TAG_SIZE, tag);
    for (i = 0; i < SKID_WIRE_TAG_SIZE; ++i) diff |= (uint8_t)(tag[i] ^ b[body - SKID_WIRE_TAG_SIZE + i]);
    if (diff != 0) return SKID_WIRE_BAD_AUTH; /* compared in constant time */
  }
  if (h) {
    h->magic = SKID_WIRE_MAGIC;
    h->version = (uint16_t)SKID_WIRE_VERSION;
    h->type = type;
    h->authenticated = tagged;
    h->sequence = skid_wire_get_u32(b + 8);
    h->sender_time_ns = skid_wire_get_u64(b + 12);
  }
  return SKID_WIRE_OK;
}

/* 8 the expected type of this socket. */
static inline int skid_wire_check_typed(const uint8_t* b, size_t length, uint16_t expected,
                                        const skid_wire_auth* a, skid_wire_header* h) {
  int r = skid_wire_decode_header(b, length, a, h);
  if (r != SKID_WIRE_OK) return r;
  return h->type == expected ? SKID_WIRE_OK : SKID_WIRE_BAD_TYPE;
}

/* 9 non-finite f64 fields, 10 limits. *out is written only when SKID_WIRE_OK is returned. */
static inline int skid_wire_decode_pose(const uint8_t* b, size_t length, const skid_wire_limits* l,
                                        const skid_wire_auth* a, skid_wire_pose* out) {
  skid_wire_header h;
  skid_wire_pose m;
  const uint8_t* p; /* set after the checks: b may be NULL */
  int r = skid_wire_check_typed(b, length, SKID_WIRE_POSE, a, &h);
  if (r != SKID_WIRE_OK) return r;
  p = b + SKID_WIRE_HEADER_SIZE;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  m.x_m = skid_wire_get_f64(p + 0);
  m.y_m = skid_wire_get_f64(p + 8);
  m.alpha_rad = skid_wire_get_f64(p + 16);
  m.capture_time_ns = skid_wire_get_u64(p + 24);
  m.quality = skid_wire_get_f64(p + 32);
  if (!isfinite(m.x_m) || !isfinite(m.y_m) || !isfinite(m.alpha_rad) || !isfinite(m.quality))
    return SKID_WIRE_NON_FINITE;
  if (!(fabs(m.x_m) < l->max_abs_position_m) || !(fabs(m.y_m) < l->max_abs_position_m) ||
      !(fabs(m.alpha_rad) < l->max_abs_heading_rad) || m.quality < 0.0 || m.quality > 1.0)
    return SKID_WIRE_OUT_OF_RANGE;
  if (out) *out = m;
  return SKID_WIRE_OK;
}

static inline int skid_wire_decode_wheel_speeds(const uint8_t* b, size_t length,
                                                const skid_wire_limits* l,
                                                const skid_wire_auth* a,
                                                skid_wire_wheel_speeds* out) {
  skid_wire_header h;
  skid_wire_wheel_speeds m;
  const uint8_t* p; /* set after the checks: b may be NULL */
  int i, r = skid_wire_check_typed(b, length, SKID_WIRE_WHEEL_SPEEDS, a, &h);
  if (r != SKID_WIRE_OK) return r;
  p = b + SKID_WIRE_HEADER_SIZE;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  for (i = 0; i < 4; ++i) m.wheel_rad_s[i] = skid_wire_get_f64(p + 8 * i);
  m.sample_time_ns = skid_wire_get_u64(p + 32);
  for (i = 0; i < 4; ++i)
    if (!isfinite(m.wheel_rad_s[i])) return SKID_WIRE_NON_FINITE;
  for (i = 0; i < 4; ++i)
    if (!(fabs(m.wheel_rad_s[i]) < l->max_abs_wheel_speed_rad_s)) return SKID_WIRE_OUT_OF_RANGE;
  if (out) *out = m;
  return SKID_WIRE_OK;
}

static inline int skid_wire_decode_wheel_command(const uint8_t* b, size_t length,
                                                 const skid_wire_limits* l,
                                                 const skid_wire_auth* a,
                                                 skid_wire_wheel_command* out) {
  skid_wire_header h;
  skid_wire_wheel_command m;
  const uint8_t* p; /* set after the checks: b may be NULL */
  int r = skid_wire_check_typed(b, length, SKID_WIRE_WHEEL_COMMAND, a, &h);
  if (r != SKID_WIRE_OK) return r;
  p = b + SKID_WIRE_HEADER_SIZE;
  m.sequence = h.sequence;
  m.sender_time_ns = h.sender_time_ns;
  m.right_rad_s = skid_wire_get_f64(p + 0);
  m.left_rad_s = skid_wire_get_f64(p + 8);
  m.mode = skid_wire_get_u32(p + 16);
  m.pose_sequence = skid_wire_get_u32(p + 20);
  m.wheel_sequence = skid_wire_get_u32(p + 24);
  m.trajectory_time_s = skid_wire_get_f64(p + 28);
  if (!isfinite(m.right_rad_s) || !isfinite(m.left_rad_s) || !isfinite(m.trajectory_time_s))
    return SKID_WIRE_NON_FINITE;
  if (m.mode < SKID_WIRE_RUN || m.mode > SKID_WIRE_STOP) return SKID_WIRE_OUT_OF_RANGE;
  if (!(fabs(m.right_rad_s) < l->max_abs_command_rad_s) ||
      !(fabs(m.left_rad_s) < l->max_abs_command_rad_s) || m.trajectory_time_s < 0.0)
    return SKID_WIRE_OUT_OF_RANGE;
  if (out) *out = m;
  return SKID_WIRE_OK;
}

/* --- sequence filter (docs/protocol.md, "Sequence numbers"): one per stream ------------ */
typedef struct {
  uint64_t restart_timeout_ns; /* default 500000000 (0.5 s) */
  int restart_run_length;      /* default 3, at least 2 */
  int has_last, has_candidate, candidate_run;
  uint32_t last, candidate;
  uint64_t last_accept_ns, run_start_ns, lost, restarts;
} skid_wire_sequence_filter;

static inline void skid_wire_sequence_filter_init(skid_wire_sequence_filter* f) {
  memset(f, 0, sizeof *f);
  f->restart_timeout_ns = 500000000u;
  f->restart_run_length = 3;
}

static inline int skid_wire_sequence_accept(skid_wire_sequence_filter* f, uint32_t seq,
                                            uint64_t now_ns, int restart) {
  if (restart)
    ++f->restarts;
  else if (f->has_last)
    f->lost += (uint32_t)(seq - f->last) - 1u;
  f->has_last = 1;
  f->last = seq;
  f->last_accept_ns = now_ns;
  f->has_candidate = 0;
  f->candidate_run = 0;
  return SKID_WIRE_OK;
}

/* Judge a decoded packet received at now_ns (receiver's monotonic clock): SKID_WIRE_OK,
 * SKID_WIRE_DUPLICATE or SKID_WIRE_STALE. */
static inline int skid_wire_sequence_check(skid_wire_sequence_filter* f, uint32_t seq,
                                           uint64_t now_ns) {
  uint32_t d = seq - f->last; /* serial arithmetic: d in [1, 2^31) newer, >= 2^31 backwards */
  int need = f->restart_run_length < 2 ? 2 : f->restart_run_length;
  if (!f->has_last) return skid_wire_sequence_accept(f, seq, now_ns, 0);
  if (d != 0 && d < 0x80000000u) return skid_wire_sequence_accept(f, seq, now_ns, 0);
  if (d == 0) return SKID_WIRE_DUPLICATE;
  /* Backwards: extend the run (each 1..16 above the previous backwards one) or start one. */
  if (f->has_candidate && seq - f->candidate >= 1u && seq - f->candidate <= 16u) {
    ++f->candidate_run;
  } else {
    f->candidate_run = 1;
    f->run_start_ns = now_ns;
  }
  f->has_candidate = 1;
  f->candidate = seq;
  /* A run begun after silence needs 2 datagrams (one replayed datagram never suffices). */
  if (f->run_start_ns >= f->last_accept_ns &&
      f->run_start_ns - f->last_accept_ns >= f->restart_timeout_ns)
    need = 2;
  if (f->candidate_run >= need) return skid_wire_sequence_accept(f, seq, now_ns, 1);
  return SKID_WIRE_STALE;
}

#ifdef __cplusplus
}
#endif
#endif /* SKID_WIRE_H */
