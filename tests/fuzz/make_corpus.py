#!/usr/bin/python3
"""Seed corpus of the fuzz targets (tests/fuzz/fuzz_*.cpp), deterministic:

    /usr/bin/python3 tests/fuzz/make_corpus.py OUT_DIR

writes OUT_DIR/<target>/<name> for protocol, config, trajectory and pcap: every message type,
every rejection case of docs/protocol.md, both sequence restart rules, the shipped configs and
trajectories with broken variants, and captures of each supported link type. Debian's python3,
standard library only (the datagrams come from tools/codec/skid_wire.py)."""
import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
sys.path.insert(0, os.path.join(ROOT, "tools", "codec"))
import skid_wire as w  # noqa: E402

NAN, INF = float("nan"), float("inf")
KEY = bytes(range(32))  # the authentication key of fuzz_protocol.cpp


def fix_crc(b):
    b = bytearray(b)
    b[-4:] = struct.pack("<I", w.crc32(b[:-4]))
    return bytes(b)


def datagrams():
    """name -> one datagram: the valid messages and one per rejection case."""
    pose = w.encode_pose(1, 2_000_000_000, 1.5, -0.25, 0.5, 1_950_000_000, 1.0)
    wheels = w.encode_wheel_speeds(7, 2_000_000_000, [1.0, 1.5, 1.5, 1.0], 1_999_000_000)
    cmds = {m: w.encode_wheel_command(42, 2_001_000_000, 0.6, 0.4, m, 1, 7, 12.25) for m in (1, 2, 3)}
    d = {"pose": pose, "wheels": wheels, "cmd_run": cmds[1], "cmd_hold": cmds[2], "cmd_stop": cmds[3]}
    # Signed with the fuzz target's key (bytes 0..31, fuzz_protocol.cpp).
    d["pose_signed"] = w.encode_pose(1, 2_000_000_000, 1.5, -0.25, 0.5, 1_950_000_000, 1.0, key=KEY)
    d["wheels_signed"] = w.encode_wheel_speeds(7, 2_000_000_000, [1.0, 1.5, 1.5, 1.0], 1_999_000_000, key=KEY)
    d["cmd_signed"] = w.encode_wheel_command(42, 2_001_000_000, 0.6, 0.4, 1, 1, 7, 12.25, key=KEY)
    for name, b in list(d.items()):
        d[name + "_short23"] = b[:23]
        d[name + "_header24"] = b[:24]
        d[name + "_minus1"] = b[:-1]
        d[name + "_plus1"] = fix_crc(b + b"\0")
        d[name + "_magic"] = b"SKIX" + b[4:]
        d[name + "_version1"] = fix_crc(b[:4] + b"\x01\x00" + b[6:])  # unsupported_version
        d[name + "_version3"] = fix_crc(b[:4] + b"\x03\x00" + b[6:])
        d[name + "_type9"] = fix_crc(b[:6] + b"\x09" + b[7:])
        d[name + "_authflag"] = fix_crc(b[:7] + bytes([b[7] ^ 0x80]) + b[8:])  # bad_auth / wrong_size
        d[name + "_tagbyte"] = fix_crc(b[:-5] + bytes([b[-5] ^ 1]) + b[-4:])  # bad_auth if signed
        d[name + "_crc"] = b[:-1] + bytes([b[-1] ^ 1])
    for i, v in enumerate((NAN, INF, -INF, 1e4, 3.0, -0.5)):
        b = bytearray(pose)
        b[20 + 8 * (i % 3):28 + 8 * (i % 3)] = struct.pack("<d", v)
        d[f"pose_bad{i}"] = fix_crc(b)
        b = bytearray(pose)
        b[52:60] = struct.pack("<d", v)
        d[f"pose_quality{i}"] = fix_crc(b)
        b = bytearray(wheels)
        b[20 + 8 * (i % 4):28 + 8 * (i % 4)] = struct.pack("<d", v * 50 if math.isfinite(v) else v)
        d[f"wheels_bad{i}"] = fix_crc(b)
        b = bytearray(cmds[1])
        b[20:28] = struct.pack("<d", v * 50 if math.isfinite(v) else v)
        d[f"cmd_bad{i}"] = fix_crc(b)
        b = bytearray(cmds[1])
        b[48:56] = struct.pack("<d", v if not math.isfinite(v) else -v)
        d[f"cmd_trajectory_time{i}"] = fix_crc(b)
    for mode in (0, 4, 0xFFFFFFFF):
        b = bytearray(cmds[1])
        b[36:40] = struct.pack("<I", mode)
        d[f"cmd_mode{mode}"] = fix_crc(b)
    # A version-1 WHEEL_COMMAND as version-1 senders sent it (52 bytes).
    d["cmd_v1_52"] = fix_crc(b"SKID" + b"\x01\x00\x03\x00" + cmds[1][8:48] + b"\0\0\0\0")
    return d


def protocol_inputs():
    """Records [len][time step in 4 ms][bytes] for fuzz_protocol."""
    def rec(b, step=1):
        return bytes([len(b), step]) + b
    out = {}
    for name, b in datagrams().items():
        out["one_" + name] = rec(b)
    pose = lambda s: w.encode_pose(s, 0, 0.0, 0.0, 0.0, 0, 1.0)  # noqa: E731
    wheel = lambda s: w.encode_wheel_speeds(s, 0, [0.0] * 4, 0)  # noqa: E731
    out["seq_forward_dup_stale"] = b"".join(rec(pose(s)) for s in (0, 1, 1, 3, 2))
    out["seq_wrap"] = b"".join(rec(wheel(s)) for s in (0xFFFFFFFE, 0xFFFFFFFF, 0, 5))
    out["seq_half_circle"] = b"".join(rec(pose(s)) for s in (100, 100 + 0x80000000, 99 + 0x80000000))
    out["seq_restart_silence"] = rec(pose(1000)) + rec(pose(10), 130) + rec(pose(11))
    out["seq_replay_after_silence"] = rec(pose(1000)) + rec(pose(10), 130) + rec(pose(10)) + rec(pose(1001))
    out["seq_run_across_silence"] = rec(pose(1000)) + rec(pose(10)) + rec(pose(11), 200)
    out["seq_restart_run"] = b"".join(rec(wheel(s)) for s in (1000, 10, 11, 12))
    out["seq_run_broken"] = b"".join(rec(wheel(s)) for s in (1000, 10, 1000, 11, 27, 44, 45))
    out["mixed_streams"] = b"".join(rec(b) for b in datagrams().values())
    return out


def config_inputs():
    out = {}
    for f in ("skid-nmpcd.yaml", "skid-sim.yaml"):
        with open(os.path.join(ROOT, "config", f), "rb") as fh:
            out[f] = fh.read()
    out["empty"] = b""
    out["null"] = b"~\n"
    out["not_a_map"] = b"- 1\n- 2\n"
    out["unknown_key"] = b"ocp:\n  horizn: 30\n"
    out["wrong_type"] = b"ocp:\n  horizon: [1, 2]\n"
    out["out_of_range"] = b"ocp:\n  horizon: -3\n  stage_dt_s: .nan\n"
    out["vector_len"] = b"ocp:\n  q_pose: [1, 2]\n"
    out["two_docs"] = b"ocp:\n  horizon: 10\n---\nocp:\n  horizon: 20\n"
    out["anchors"] = b"a: &x {horizon: 5}\nocp: *x\n"
    out["daemon"] = (b"daemon:\n  allowed_senders: [127.0.0.1, 300.1.1.1]\n  pose_port: 70000\n"
                     b"  limits:\n    max_abs_position_m: 0\n")
    out["trajectory"] = b"trajectory:\n  name: circle\n  radius_m: 1e308\n"
    out["bad_yaml"] = b"ocp: {horizon: [\n"
    return out


def trajectory_inputs():
    out = {}
    tdir = os.path.join(ROOT, "config", "trajectories")
    for f in sorted(os.listdir(tdir)):
        if f.endswith((".csv", ".tum")):
            with open(os.path.join(tdir, f), "rb") as fh:
                out[f] = fh.read()
    rows = "".join(f"{t},{0.3 * t:.3f},{0.01 * t * t:.4f}\n" for t in range(8))
    out["csv_txy"] = ("t,x,y\n" + rows).encode()
    out["csv_alpha"] = ("t,x,y,alpha\n" + "".join(f"{t},{t},0,{3.1 * t}\n" for t in range(6))).encode()
    out["csv_too_few"] = b"t,x,y\n0,0,0\n1,1,0\n"
    out["csv_time_back"] = b"t,x,y\n0,0,0\n2,1,0\n1,2,0\n3,3,0\n4,4,0\n"
    out["csv_nan"] = b"t,x,y\n0,0,0\n1,nan,0\n2,2,0\n3,3,0\n"
    out["csv_huge"] = b"t,x,y\n0,0,0\n1e308,1,0\n2e308,2,0\n3e308,3,0\n"
    out["csv_bad_header"] = b"time,x\n0,0\n"
    out["tum"] = "".join(f"{100 + t} {t} 0 0 0 0 0 1\n" for t in range(6)).encode()
    out["tum_bad_quat"] = "".join(f"{t} {t} 0 0 0 0 0 0\n" for t in range(6)).encode()
    out["empty"] = b""
    out["comments_only"] = b"# nothing\n\n"
    return out


def ipv4_udp(payload, dst_port, src=(127, 0, 0, 1), frag=0):
    udp = struct.pack(">HHHH", 40000, dst_port, 8 + len(payload), 0) + payload
    ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 1, frag, 64, 17, 0,
                     bytes(src), bytes((127, 0, 0, 1)))
    return ip + udp


def pcap(linktype, frames, nano=True, snaplen=65535):
    magic = 0xA1B23C4D if nano else 0xA1B2C3D4
    out = struct.pack("<IHHiIII", magic, 2, 4, 0, 0, snaplen, linktype)
    for t_ns, frame in frames:
        sub = t_ns % 1_000_000_000 if nano else (t_ns % 1_000_000_000) // 1000
        cap = frame[:snaplen]
        out += struct.pack("<IIII", t_ns // 1_000_000_000, sub, len(cap), len(frame)) + cap
    return out


def link(linktype, ip):
    if linktype == 1:  # Ethernet
        return b"\0" * 12 + b"\x08\x00" + ip
    if linktype == 0:  # BSD loopback, host order
        return struct.pack("<I", 2) + ip
    if linktype == 113:  # Linux cooked
        return b"\0" * 14 + b"\x08\x00" + ip
    if linktype == 276:  # Linux cooked v2
        return b"\x08\x00" + b"\0" * 18 + ip
    return ip  # raw IPv4 (101, 228)


def pcap_inputs():
    d = datagrams()
    streams = []
    t = 1_700_000_000_000_000_000
    for k in range(40):
        wheels = w.encode_wheel_speeds(k, t, [0.0] * 4, t)
        streams.append((t, ipv4_udp(wheels, 47602)))
        if k % 10 == 0:
            streams.append((t, ipv4_udp(w.encode_pose(k // 10, t, 0.0, 0.0, 0.0, t, 1.0), 47601)))
        streams.append((t + 100_000, ipv4_udp(w.encode_wheel_command(k, t, 0.0, 0.0, 2, 0, k), 47603)))
        t += 1_000_000
    out = {}
    for lt in (1, 0, 101, 113, 228, 276):
        out[f"streams_lt{lt}"] = pcap(lt, [(ts, link(lt, ip)) for ts, ip in streams])
    out["streams_usec"] = pcap(1, [(ts, link(1, ip)) for ts, ip in streams], nano=False)
    out["rejects"] = pcap(101, [(t + i, ipv4_udp(b, 47601 if i % 2 else 47602))
                                for i, b in enumerate(d.values())])
    out["snaplen"] = pcap(1, [(ts, link(1, ip)) for ts, ip in streams], snaplen=60)
    out["unknown_link"] = pcap(147, [(ts, ip) for ts, ip in streams[:5]])
    out["backwards_time"] = pcap(101, [(t - i * 1_000_000, ip) for i, (_, ip) in enumerate(streams[:20])])
    out["time_jump"] = pcap(101, [(t, streams[0][1]), (t + 10**17, streams[1][1])])
    out["fragment_and_foreign"] = pcap(101, [(t, ipv4_udp(d["pose"], 47601, frag=0x2000)),
                                             (t + 1, ipv4_udp(d["pose"], 47601, src=(10, 0, 0, 9)))])
    full = out["streams_lt1"]
    out["cut_short"] = full[: len(full) // 2 + 7]
    out["header_only"] = full[:24]
    out["vlan"] = pcap(1, [(t, b"\0" * 12 + b"\x81\x00\x00\x01\x08\x00" + streams[0][1])])
    return out


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    total = 0
    for target, inputs in (("protocol", protocol_inputs()), ("config", config_inputs()),
                           ("trajectory", trajectory_inputs()), ("pcap", pcap_inputs())):
        d = os.path.join(sys.argv[1], target)
        os.makedirs(d, exist_ok=True)
        for name, data in inputs.items():
            with open(os.path.join(d, name), "wb") as fh:
                fh.write(data)
        total += len(inputs)
        print(f"make_corpus: {target}: {len(inputs)} seeds in {d}")
    print(f"make_corpus: {total} seeds")


if __name__ == "__main__":
    main()
