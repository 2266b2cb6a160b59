#!/usr/bin/python3
"""tools/codec/skid_wire.py against the C++ codec: `wire_codec_test --dump` prints every vector
with the C++ verdict; this decodes (and re-encodes) each with the Python module and runs the
sequence events through its SequenceFilter. Exit 1 on the first disagreement."""
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "codec"))
import skid_wire  # noqa: E402


TEST_KEY = bytes(range(32))  # the key of the signed vectors (tests/codec/c_side.h)


def reencode(t, m, key):
    if t == skid_wire.POSE:
        return skid_wire.encode_pose(m["sequence"], m["sender_time_ns"], m["x_m"], m["y_m"],
                                     m["alpha_rad"], m["capture_time_ns"], m["quality"], key=key)
    if t == skid_wire.WHEEL_SPEEDS:
        return skid_wire.encode_wheel_speeds(m["sequence"], m["sender_time_ns"], m["wheel_rad_s"],
                                             m["sample_time_ns"], key=key)
    return skid_wire.encode_wheel_command(m["sequence"], m["sender_time_ns"], m["right_rad_s"],
                                          m["left_rad_s"], m["mode"], m["pose_sequence"],
                                          m["wheel_sequence"], m["trajectory_time_s"], key=key)


def main():
    out = subprocess.run([sys.argv[1], "--dump"], check=True, capture_output=True, text=True).stdout
    n_decode = n_seq = 0
    f = skid_wire.SequenceFilter()
    for line in out.splitlines():
        w = line.split()
        if w[0] == "D":
            t, data, want = int(w[1]), bytes.fromhex(w[2]) if w[2] != "-" else b"", w[3]
            key = TEST_KEY if w[4] == "1" else None
            got, m = skid_wire.decode(data, t, key=key)
            if got != want:
                sys.exit(f"decode type {t} {w[2]} keyed {w[4]}: python {got}, C++ {want}")
            if got == "none" and reencode(t, m, key) != data:
                sys.exit(f"re-encode differs: {w[2]}")
            n_decode += 1
        elif w[0] == "R":
            f = skid_wire.SequenceFilter()
        else:
            got = f.check(int(w[1]), int(w[2]))
            if (got, f.lost, f.restarts) != (w[3], int(w[4]), int(w[5])):
                sys.exit(f"sequence {w[1]} at {w[2]}: python {got} lost {f.lost} restarts "
                         f"{f.restarts}, C++ {w[3]} lost {w[4]} restarts {w[5]}")
            n_seq += 1
    if n_decode < 100 or n_seq < 1000:
        sys.exit(f"too few vectors ({n_decode} datagrams, {n_seq} sequence events)")
    print(f"check_python: {n_decode} datagrams and {n_seq} sequence events agree with C++")


if __name__ == "__main__":
    main()
