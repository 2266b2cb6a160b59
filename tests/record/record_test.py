#!/usr/bin/python3
"""skid-record (tools/skid-record) against a taught drive with a known path (ctest record_*).

Debian's /usr/bin/python3 with python3-numpy. The drive: stand, 10 m straight ahead, stand,
5 m back (a direction change), stand, a quarter left turn of radius 8 m, stand; VSLAM fixes at
20 Hz with 1 cm / 3 mrad noise and 60 ms latency, encoded with the reference codec
(tools/codec/skid_wire.py). Case `capture`: a pcap of it, with a second platform's POSE stream on
another port; the path file must lie on the true path, keep the stops (and so the reversal),
keep the spacing, load in the daemon (skid-nmpcd --check-config) and be repeated in closed loop
(skid-eval) within 1 cm RMS. Case `live`: a shorter
drive sent over loopback UDP at its real rate while skid-record listens.
"""
import argparse
import json
import math
import os
import random
import socket
import struct
import subprocess
import sys
import threading
import time

CODEC = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, os.pardir, "tools", "codec")
sys.path.insert(0, CODEC)
import skid_wire  # noqa: E402

RATE_HZ, NOISE_M, NOISE_RAD, LATENCY_S = 20.0, 0.01, 0.003, 0.06
SPACING_M, SMOOTH_M = 0.25, 0.3


def leg(kind, length_or_angle, speed, **kw):
    return dict(kind=kind, size=length_or_angle, speed=speed, **kw)


ACCEL_MPS2 = 0.08  # a heavy machine's gentle start and stop: 0.16 rad/s^2 at the wheels, < du_max 0.2


def profile(L, v):
    """Duration and distance-at-time of a trapezoidal speed profile over L (peak v, ACCEL_MPS2)."""
    ta = v / ACCEL_MPS2
    if ACCEL_MPS2 * ta * ta >= L:  # triangular: never reaches v
        ta = math.sqrt(L / ACCEL_MPS2)
        v = ACCEL_MPS2 * ta
    tc = (L - ACCEL_MPS2 * ta * ta) / v
    T = 2 * ta + tc

    def s(t):
        if t < ta:
            return 0.5 * ACCEL_MPS2 * t * t
        if t < ta + tc:
            return 0.5 * ACCEL_MPS2 * ta * ta + v * (t - ta)
        d = T - t
        return L - 0.5 * ACCEL_MPS2 * d * d
    return T, s


def drive(legs):
    """The true pose as a function of time, the stops [(t0, t1, x, y)] and a dense sampling of the
    geometric path. Each moving leg has a trapezoidal speed profile (at rest at both ends)."""
    segs, t, x, y, a = [], 0.0, 0.0, 0.0, 0.0
    stops = []
    for lg in legs:
        if lg["kind"] == "stand":
            stops.append((t, t + lg["size"], x, y))
            segs.append((t, t + lg["size"], "stand", (x, y, a), None))
            t += lg["size"]
            continue
        L = lg["size"] if lg["kind"] != "arc" else lg["size"] * lg["radius"]
        T, s_of_t = profile(L, lg["speed"])
        p = (x, y, a, L, lg.get("radius", 0.0))
        segs.append((t, t + T, lg["kind"], p, s_of_t))
        x, y, a = pose_on(lg["kind"], p, L)
        t += T

    def at(tq):
        for t0, t1, kind, p, s_of_t in segs:
            if tq <= t1:
                return p if kind == "stand" else pose_on(kind, p, s_of_t(tq - t0))
        return (x, y, a)

    dense = []
    for _, _, kind, p, _ in segs:
        if kind != "stand":
            n = int(p[3] / 0.002) + 1
            dense += [pose_on(kind, p, p[3] * i / n)[:2] for i in range(n + 1)]
    return at, t, stops, dense


def pose_on(kind, p, s):
    x, y, a = p[0], p[1], p[2]
    if kind == "ahead":
        return (x + s * math.cos(a), y + s * math.sin(a), a)
    if kind == "back":
        return (x - s * math.cos(a), y - s * math.sin(a), a)
    r = p[4]  # arc to the left
    da = s / r
    return (x + r * (math.sin(a + da) - math.sin(a)), y - r * (math.cos(a + da) - math.cos(a)), a + da)


def fixes(at, duration_s, seed, offset=(0.0, 0.0)):
    """[(arrival s, datagram)] of VSLAM fixes at RATE_HZ with noise; sender clock in ns."""
    rng = random.Random(seed)
    out = []
    for k in range(int(duration_s * RATE_HZ) + 1):
        tc = k / RATE_HZ
        x, y, a = at(tc)
        x += rng.gauss(0, NOISE_M) + offset[0]
        y += rng.gauss(0, NOISE_M) + offset[1]
        a = math.remainder(a + rng.gauss(0, NOISE_RAD), 2 * math.pi)
        ta = tc + LATENCY_S
        out.append((ta, skid_wire.encode_pose(k, int(ta * 1e9), x, y, a, int(tc * 1e9))))
    return out


def write_pcap(path, streams):
    """Ethernet/IPv4/UDP frames (nanosecond pcap) of [(arrival s, src ip, dst port, data)]."""
    with open(path, "wb") as f:
        f.write(struct.pack("<IHHiIII", 0xA1B23C4D, 2, 4, 0, 0, 65535, 1))
        for t, src, port, d in sorted(streams, key=lambda r: r[0]):
            udp = struct.pack(">HHHH", 49152, port, 8 + len(d), 0) + d
            ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(udp), 0, 0x4000, 64, 17, 0,
                             socket.inet_aton(src), socket.inet_aton("127.0.0.1")) + udp
            frame = b"\x00" * 12 + b"\x08\x00" + ip
            ns = 1700000000 * 10**9 + int(round(t * 1e9))
            f.write(struct.pack("<IIII", ns // 10**9, ns % 10**9, len(frame), len(frame)) + frame)


def read_path(path):
    lines = open(path).read().splitlines()
    assert lines[0].startswith("# skid-record"), lines[0]
    assert lines[1] == "t,x,y", lines[1]
    return [tuple(float(v) for v in ln.split(",")) for ln in lines[2:]]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", required=True, choices=["capture", "live"])
    ap.add_argument("--tool", required=True)
    ap.add_argument("--daemon", required=True, help="skid-nmpcd, for --check-config of the path")
    ap.add_argument("--eval", required=True, help="skid-eval, to repeat the path in closed loop")
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    errors = 0

    def expect(ok, what):
        nonlocal errors
        print(f"{what}: {'ok' if ok else 'FAIL'}")
        errors += not ok

    out = os.path.join(a.work, "path.csv")
    if a.case == "capture":
        # Peak speeds within the default wheel bounds (u_max 0.8 rad/s: 0.4 m/s).
        legs = [leg("stand", 3.0, 0), leg("ahead", 10.0, 0.35), leg("stand", 3.0, 0),
                leg("back", 5.0, 0.3), leg("stand", 2.0, 0), leg("arc", math.pi / 2, 0.3, radius=8.0),
                leg("stand", 3.0, 0)]
        at, duration, stops, dense = drive(legs)
        ours = [(t, "127.0.0.3", 47601, d) for t, d in fixes(at, duration, 1)]
        # A second platform on the next ports, 3 m to the side: not ours.
        other = [(t + 0.013, "127.0.0.13", 47611, d) for t, d in fixes(at, duration, 2, (0.0, 3.0))]
        pcap = os.path.join(a.work, "drive.pcap")
        write_pcap(pcap, ours + other)
        r = subprocess.run(["/usr/bin/python3", a.tool, "--capture", pcap, "--out", out,
                            "--spacing-m", str(SPACING_M), "--smooth-m", str(SMOOTH_M)],
                           capture_output=True, text=True, timeout=300)
    else:
        legs = [leg("stand", 1.5, 0), leg("ahead", 3.0, 0.6), leg("stand", 1.5, 0)]
        at, duration, stops, dense = drive(legs)
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        probe.close()
        p = subprocess.Popen(["/usr/bin/python3", a.tool, "--listen", "--pose-port", str(port),
                              "--duration-s", str(duration + 3.0), "--out", out],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        time.sleep(1.0)  # skid-record is listening
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        start = time.monotonic()
        for t, d in fixes(at, duration, 3):
            time.sleep(max(0.0, start + t - time.monotonic()))
            tx.sendto(d, ("127.0.0.1", port))
        tx.close()
        stdout, stderr = p.communicate(timeout=duration + 30)
        r = subprocess.CompletedProcess(p.args, p.returncode, stdout, stderr)
    print(r.stdout + r.stderr)
    expect(r.returncode == 0, f"skid-record exits 0 ({r.returncode})")
    if r.returncode != 0:
        return 1
    rows = read_path(out)
    expect(all(b[0] > a_[0] for a_, b in zip(rows, rows[1:])), f"{len(rows)} rows, times increasing")
    # On the true path: the distance of each row to the densely sampled geometry.
    def dist(x, y):
        return min(math.hypot(x - px, y - py) for px, py in dense) if dense else 0.0
    d = [dist(x, y) for _, x, y in rows]
    rms = math.sqrt(sum(v * v for v in d) / len(d))
    # Measured: RMS 3.7 mm, max 7.2 mm from the capture, 2.3 / 4.1 mm live; bounds 5 and 14 mm.
    expect(rms <= 0.005 and max(d) <= 0.014,
           f"distance to the true path: RMS {rms * 1000:.2f} mm <= 5, max {max(d) * 1000:.2f} mm <= 14")
    # Spacing: no step longer than the spacing (plus the smoothing's wiggle).
    steps = [math.hypot(b[1] - a_[1], b[2] - a_[2]) for a_, b in zip(rows, rows[1:])]
    expect(max(steps) <= SPACING_M * 1.1, f"longest step {max(steps):.3f} m <= 1.1 x spacing")
    # The stops: each true stop is a run of rows at one position within 1 cm of it, held for
    # the stop less up to the stop window (0.5 s at either end).
    # Held: maximal runs of rows at one position (first time, last time, x, y).
    held, i = [], 0
    while i < len(rows):
        j = i
        while j + 1 < len(rows) and rows[j + 1][1:] == rows[i][1:]:
            j += 1
        if j > i:
            held.append((rows[i][0], rows[j][0], rows[i][1], rows[i][2]))
        i = j + 1
    for ts, te, x, y in stops:
        match = [h for h in held if math.hypot(h[2] - x, h[3] - y) <= 0.01]
        ok = len(match) == 1 and match[0][1] - match[0][0] >= (te - ts) - 1.0
        expect(ok, f"stop at ({x:.2f}, {y:.2f}) for {te - ts:.1f} s kept "
                   f"({'held %.2f s' % (match[0][1] - match[0][0]) if match else 'not found'})")
    expect(len(held) == len(stops), f"{len(held)} stops in the path, {len(stops)} driven")
    if a.case == "capture":
        far = max(x for _, x, y in rows if abs(y) < 0.5)  # the straight part, before the turn
        expect(abs(far - 10.0) <= 0.01, f"the reversal kept: the path reaches x = {far:.4f} (10)")
        expect(abs(rows[-1][0] - rows[0][0] - duration) <= 0.2,
               f"the path lasts {rows[-1][0] - rows[0][0]:.2f} s, the drive {duration:.2f} s")
        # The daemon loads it (bidirectional: the path backs up).
        cfg = os.path.join(a.work, "repeat.yaml")
        open(cfg, "w").write(f"trajectory: {{name: {out}}}\ndrive: {{direction: bidirectional}}\n")
        c = subprocess.run([a.daemon, "--check-config", "--config", cfg], capture_output=True,
                           text=True, timeout=120)
        print(c.stdout + c.stderr)
        expect(c.returncode == 0, f"skid-nmpcd --check-config loads the path (exit {c.returncode})")
        # Repeated in closed loop (skid-eval: the default simulated plant, its slip unknown to
        # the model, RTI at 1 kHz): the goal is 1 cm RMS against the recorded path; measured
        # 0.74 cm RMS, 3.52 cm max.
        js = os.path.join(a.work, "repeat.json")
        e = subprocess.run([a.eval, "--trajectory", out, "--config", cfg, "--solver", "rti",
                            "--summary-json", js], capture_output=True, text=True, timeout=300)
        print(e.stdout[-1500:] + e.stderr[-1500:])
        if e.returncode == 0:
            run = json.load(open(js))["trajectories"][0]
            pe = run["position_error_m"]
            expect(pe["rms"] <= 0.01, f"repeated: position RMS {pe['rms'] * 100:.2f} cm <= 1 cm "
                                      f"(max {pe['max'] * 100:.2f} cm)")
            # skid-eval runs the daemon's cycle: the repeat starts through the start gate and ends
            # FINISHED with no mode change for a fault (no off_path, no DECEL for a failure).
            reasons = [m["reason"] for m in run["mode_changes"]]
            expect(run["final_state"] == "FINISHED" and
                   reasons == ["started", "end_of_trajectory", "trajectory_complete"] and
                   run["gate"]["blocked_cycles"] == 0,
                   f"repeated: {run['final_state']} after {reasons}, gate held "
                   f"{run['gate']['blocked_cycles']} cycles")
        else:
            expect(False, f"skid-eval on the path exits {e.returncode}")
        # Bad inputs: no POSE on the port is a data error, a bad flag a usage error.
        r = subprocess.run(["/usr/bin/python3", a.tool, "--capture", pcap, "--out", out,
                            "--pose-port", "47699"], capture_output=True, text=True, timeout=60)
        expect(r.returncode == 65 and "POSE fixes" in r.stderr, f"no POSE on the port: exit {r.returncode} (65)")
        r = subprocess.run(["/usr/bin/python3", a.tool, "--capture", pcap, "--out", out,
                            "--spacing-m", "0"], capture_output=True, text=True, timeout=60)
        expect(r.returncode == 64 and "--spacing-m" in r.stderr, f"--spacing-m 0: exit {r.returncode} (64)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
