"""Reference codec of the skid-nmpc wire protocol, version 2 (docs/protocol.md).

Python 3 standard library only (struct, zlib, hmac): encode, decode in the normative order of
checks, CRC-32, the optional authentication tag (key=bytes: HMAC-SHA256 truncated to 16 bytes)
and the sequence filter. Used by the end-to-end tests (tests/e2e/e2e.py) and checked
against the C++ codec on the same vectors (tests/codec/, ctest wire_codec_python).

    python3 skid_wire.py HEX...   decode each hex datagram and print the result
"""
import hashlib
import hmac
import math
import struct
import sys
import zlib

MAGIC, VERSION, VERSION_1 = 0x44494B53, 2, 1
AUTH_FLAG, TAG_SIZE = 0x8000, 16  # type bit 15: a tag follows the payload
POSE, WHEEL_SPEEDS, WHEEL_COMMAND = 1, 2, 3
RUN, HOLD, STOP = 1, 2, 3
HEADER_SIZE, CRC_SIZE = 20, 4
SIZES = {POSE: 64, WHEEL_SPEEDS: 64, WHEEL_COMMAND: 60}  # without a tag
# Reject reasons: the names (and order) of skid::protocol::RejectReason.
REASONS = ("none", "wrong_size", "bad_magic", "bad_version", "bad_type", "bad_crc",
           "non_finite", "out_of_range", "stale", "duplicate", "foreign_sender",
           "unsupported_version", "bad_auth")
DEFAULT_LIMITS = {"max_abs_position_m": 1e4, "max_abs_heading_rad": 1e4,
                  "max_abs_wheel_speed_rad_s": 50.0, "max_abs_command_rad_s": 50.0}

_HEADER = struct.Struct("<IHHIQ")
_PAYLOAD = {POSE: struct.Struct("<dddQd"), WHEEL_SPEEDS: struct.Struct("<ddddQ"),
            WHEEL_COMMAND: struct.Struct("<ddIIId")}


def crc32(data):
    """CRC-32/IEEE (zlib's): reflected 0xEDB88320, init and final xor 0xFFFFFFFF."""
    return zlib.crc32(bytes(data)) & 0xFFFFFFFF


def tag(key, data):
    """The 16-byte truncated HMAC-SHA256 of data (header and payload) under key."""
    return hmac.new(bytes(key), bytes(data), hashlib.sha256).digest()[:TAG_SIZE]


def message(mtype, seq, sender_ns, payload, magic=MAGIC, version=VERSION, crc_ok=True, key=None):
    """header | payload | [tag] | CRC. magic, version and crc_ok=False build invalid datagrams;
    key (bytes) signs the datagram (type bit 15, tag before the CRC)."""
    flags = AUTH_FLAG if key is not None else 0
    body = _HEADER.pack(magic, version, mtype | flags, seq & 0xFFFFFFFF, sender_ns) + payload
    if key is not None:
        body += tag(key, body)
    crc = crc32(body)
    if not crc_ok:
        crc ^= 0x1
    return body + struct.pack("<I", crc)


def pose_payload(x_m, y_m, alpha_rad, capture_ns, quality=1.0):
    return _PAYLOAD[POSE].pack(x_m, y_m, alpha_rad, capture_ns, quality)


def wheel_payload(wheel_rad_s, sample_ns):
    """wheel_rad_s: FL, FR, RR, RL."""
    return _PAYLOAD[WHEEL_SPEEDS].pack(*wheel_rad_s, sample_ns)


def command_payload(right_rad_s, left_rad_s, mode, pose_seq, wheel_seq, trajectory_time_s=0.0):
    return _PAYLOAD[WHEEL_COMMAND].pack(right_rad_s, left_rad_s, mode, pose_seq, wheel_seq,
                                        trajectory_time_s)


def encode_pose(seq, sender_ns, x_m, y_m, alpha_rad, capture_ns, quality=1.0, key=None):
    return message(POSE, seq, sender_ns, pose_payload(x_m, y_m, alpha_rad, capture_ns, quality),
                   key=key)


def encode_wheel_speeds(seq, sender_ns, wheel_rad_s, sample_ns, key=None):
    return message(WHEEL_SPEEDS, seq, sender_ns, wheel_payload(wheel_rad_s, sample_ns), key=key)


def encode_wheel_command(seq, sender_ns, right_rad_s, left_rad_s, mode, pose_seq, wheel_seq,
                         trajectory_time_s=0.0, key=None):
    return message(WHEEL_COMMAND, seq, sender_ns,
                   command_payload(right_rad_s, left_rad_s, mode, pose_seq, wheel_seq,
                                   trajectory_time_s), key=key)


def decode_header(data, key=None):
    """Checks 1-7 of docs/protocol.md (key: None = authentication off). Returns (reason, header
    dict or None)."""
    data = bytes(data)
    if len(data) < HEADER_SIZE + CRC_SIZE:
        return "wrong_size", None
    magic, version, type_field, seq, sender_ns = _HEADER.unpack_from(data)
    if magic != MAGIC:
        return "bad_magic", None
    if version == VERSION_1:
        return "unsupported_version", None
    if version != VERSION:
        return "bad_version", None
    tagged, mtype = bool(type_field & AUTH_FLAG), type_field & ~AUTH_FLAG
    if mtype not in SIZES:
        return "bad_type", None
    body = SIZES[mtype] - CRC_SIZE + (TAG_SIZE if tagged else 0)
    if len(data) != body + CRC_SIZE:
        return "wrong_size", None
    if struct.unpack_from("<I", data, body)[0] != crc32(data[:body]):
        return "bad_crc", None
    if tagged != (key is not None):
        return "bad_auth", None
    if tagged and not hmac.compare_digest(tag(key, data[:body - TAG_SIZE]),
                                          data[body - TAG_SIZE:body]):
        return "bad_auth", None
    return "none", {"type": mtype, "sequence": seq, "sender_time_ns": sender_ns,
                    "authenticated": tagged}


def decode(data, expected_type, limits=None, key=None):
    """Checks 1-10 for a socket that expects expected_type. Returns (reason, fields or None)."""
    lim = dict(DEFAULT_LIMITS, **(limits or {}))
    reason, h = decode_header(data, key)
    if reason != "none":
        return reason, None
    if h["type"] != expected_type:
        return "bad_type", None
    values = _PAYLOAD[expected_type].unpack_from(bytes(data), HEADER_SIZE)
    m = {"sequence": h["sequence"], "sender_time_ns": h["sender_time_ns"]}
    if expected_type == POSE:
        x, y, a, capture_ns, q = values
        m.update(x_m=x, y_m=y, alpha_rad=a, capture_time_ns=capture_ns, quality=q)
        if not all(math.isfinite(v) for v in (x, y, a, q)):
            return "non_finite", None
        pmax = lim["max_abs_position_m"]
        if not (abs(x) < pmax and abs(y) < pmax and abs(a) < lim["max_abs_heading_rad"]
                and 0.0 <= q <= 1.0):
            return "out_of_range", None
    elif expected_type == WHEEL_SPEEDS:
        w, sample_ns = list(values[:4]), values[4]
        m.update(wheel_rad_s=w, sample_time_ns=sample_ns)
        if not all(math.isfinite(v) for v in w):
            return "non_finite", None
        if not all(abs(v) < lim["max_abs_wheel_speed_rad_s"] for v in w):
            return "out_of_range", None
    else:
        right, left, mode, pose_seq, wheel_seq, traj_s = values
        m.update(right_rad_s=right, left_rad_s=left, mode=mode, pose_sequence=pose_seq,
                 wheel_sequence=wheel_seq, trajectory_time_s=traj_s)
        if not (math.isfinite(right) and math.isfinite(left) and math.isfinite(traj_s)):
            return "non_finite", None
        if mode not in (RUN, HOLD, STOP):
            return "out_of_range", None
        cmax = lim["max_abs_command_rad_s"]
        if not (abs(right) < cmax and abs(left) < cmax and traj_s >= 0.0):
            return "out_of_range", None
    return "none", m


class SequenceFilter:
    """One stream's sequence judgement (docs/protocol.md, "Sequence numbers")."""

    def __init__(self, restart_timeout_ns=500_000_000, restart_run_length=3):
        self.restart_timeout_ns = restart_timeout_ns
        self.restart_run_length = max(2, restart_run_length)
        self.last = None
        self.last_accept_ns = 0
        self.candidate = None
        self.run = 0
        self.run_start_ns = 0
        self.lost = 0
        self.restarts = 0

    def _accept(self, seq, now_ns, restart):
        if restart:
            self.restarts += 1
        elif self.last is not None:
            self.lost += ((seq - self.last) & 0xFFFFFFFF) - 1
        self.last, self.last_accept_ns = seq, now_ns
        self.candidate, self.run = None, 0
        return "none"

    def check(self, seq, now_ns):
        """'none' (accepted), 'duplicate' or 'stale'."""
        if self.last is None:
            return self._accept(seq, now_ns, False)
        d = (seq - self.last) & 0xFFFFFFFF
        if d >= 0x80000000:
            d -= 1 << 32  # int32: -2^31 (exactly half the circle) counts as backwards
        if d > 0:
            return self._accept(seq, now_ns, False)
        if d == 0:
            return "duplicate"
        step = (seq - self.candidate) & 0xFFFFFFFF if self.candidate is not None else 0
        if 1 <= step <= 16:
            self.run += 1
        else:
            self.run, self.run_start_ns = 1, now_ns
        self.candidate = seq
        # A run begun after silence needs 2 datagrams: one replayed datagram never suffices.
        silent = (self.run_start_ns >= self.last_accept_ns
                  and self.run_start_ns - self.last_accept_ns >= self.restart_timeout_ns)
        if self.run >= (2 if silent else self.restart_run_length):
            return self._accept(seq, now_ns, True)
        return "stale"


def _main(argv):
    for text in argv:
        data = bytes.fromhex(text)
        reason, h = decode_header(data)
        if reason != "none":
            print(reason)
            continue
        reason, m = decode(data, h["type"])
        print(reason, m if m else "")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
