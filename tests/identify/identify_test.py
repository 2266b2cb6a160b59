#!/usr/bin/python3
"""skid-identify against captures of the simulated plant with known parameters (ctest identify_*).

Debian's /usr/bin/python3 with python3-numpy. Each case writes a 180 s capture with
make_identify_log (the simulated plant, src/plant/plant.cpp), runs tools/skid-identify on it and checks
the recovered parameters against the truth the generator printed. Tolerances are set from
measurement (seeds 1-3, this file's cases), with the margin written beside each.
"""
import argparse
import json
import os
import struct
import subprocess
import sys

# Plant settings per case. "open loop": the low-level PI loop switched off (feed-forward only),
# so the wheel response seen from the setpoint is the drive itself: tau, dead zone and the
# acceleration limit are the plant's own numbers.
OPEN_LOOP = ["vel_kp=0", "vel_ki=0", "dead_zone_compensation_rad_s=0"]
CASES = {
    "default": (1, OPEN_LOOP),
    # The mismatched platform (docs/estimation.md): radius -4 %, ICR expansion 1.5, lateral slip
    # 0.15, a slow drive with a wide dead zone, and twice the VSLAM noise.
    "mismatch": (2, OPEN_LOOP + ["wheel_radius_m=0.48", "icr_expansion=1.5",
                                 "lateral_slip_gain=0.15", "drive_time_constant_s=0.3",
                                 "drive_dead_zone_rad_s=0.08", "vslam_position_noise_m=0.02"]),
    # The default plant with its PI wheel loop: the drive fit sees the closed loop.
    "closed_loop": (3, []),
    # A large lateral slip seen through precise fixes (docs/identification.md: it needs both to
    # be identifiable): its value, sign included, is recovered, not only an interval around it.
    "lateral": (4, OPEN_LOOP + ["lateral_slip_gain=0.4", "vslam_position_noise_m=0.002",
                                "vslam_heading_noise_rad=0.0005"]),
    # The default plant's capture merged with a second daemon / simulator pair's (the mismatched
    # plant) on the ports 10 higher and other addresses: each pair is recovered by its ports.
    "two_pairs": (1, OPEN_LOOP),
    # The second pair on the same ports from other addresses: the mixed streams are warned
    # about, and --senders recovers the first pair.
    "same_port": (1, OPEN_LOOP),
}
# The second pair of two_pairs / same_port: the mismatched plant, another seed.
SECOND = (5, CASES["mismatch"][1])


def fail(msg):
    print("FAIL: " + msg)
    return 1


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)


def merge_pcaps(a, b, out):
    """One capture of two (same header: make_identify_log writes both), records in time order."""
    def records(path):
        data = open(path, "rb").read()
        recs, off = [], 24
        while off + 16 <= len(data):
            sec, frac, caplen, _ = struct.unpack_from("<IIII", data, off)
            recs.append(((sec, frac), data[off:off + 16 + caplen]))
            off += 16 + caplen
        return data[:24], recs
    head, ra = records(a)
    head_b, rb = records(b)
    assert head == head_b, "the two captures differ in their headers"
    with open(out, "wb") as f:
        f.write(head)
        for _, r in sorted(ra + rb, key=lambda x: x[0]):
            f.write(r)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", required=True, choices=sorted(CASES))
    ap.add_argument("--generator", required=True)
    ap.add_argument("--tool", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    seed, params = CASES[a.case]
    pcap = os.path.join(a.work, "capture.pcap")
    g = run([a.generator, pcap, str(seed), "180"] + params)
    if g.returncode != 0:
        return fail("generator: " + g.stderr)
    truth = json.loads(g.stdout)
    errors = 0

    def expect(ok, what):
        nonlocal errors
        print(f"{what}: {'ok' if ok else 'FAIL'}")
        errors += not ok

    if a.case in ("two_pairs", "same_port"):
        # The second pair: 10 ports higher (two_pairs) or on the same ports (same_port), from
        # 127.0.0.11-13 instead of 127.0.0.1-3.
        second = os.path.join(a.work, "second.pcap")
        base = ["port_base=47611"] if a.case == "two_pairs" else []
        g2 = run([a.generator, second, str(SECOND[0]), "180", "host_base=10"] + base + SECOND[1])
        if g2.returncode != 0:
            return fail("generator: " + g2.stderr)
        truth2 = json.loads(g2.stdout)
        merged = os.path.join(a.work, "merged.pcap")
        merge_pcaps(pcap, second, merged)
        pcap = merged

    def identify(extra, tag):
        """Runs skid-identify on the capture: (exit code, stdout + stderr, estimates or None)."""
        out_json = os.path.join(a.work, f"fit{tag}.json")
        r = run(["/usr/bin/python3", a.tool, pcap, "--json", out_json] + extra)
        print(f"--- skid-identify {' '.join(extra)}\n" + r.stdout + r.stderr)
        est = None
        if r.returncode == 0:
            est = {k: (v["estimate"], v["ci95"]) for k, v in json.load(open(out_json)).items()}
        return r, est

    out_yaml = os.path.join(a.work, "platform.yaml")
    extra = ["--yaml", out_yaml, "--residuals-csv", os.path.join(a.work, "residuals.csv")]
    if a.case == "same_port":
        r, _ = identify([], "_mixed")
        expect("warning: mixed streams: POSE to port 47601 from 2 senders" in r.stderr,
               "same ports, two senders: the mixed-streams warning")
        extra += ["--senders", "127.0.0.1,127.0.0.2,127.0.0.3"]
    r, fit = identify(extra, "")
    if r.returncode != 0:
        return fail(f"skid-identify exited {r.returncode}")
    expect("short log" not in r.stderr, "a 180 s log: no short-log warning")
    expect("mixed streams" not in r.stderr, "one sender per stream: no mixed-streams warning")
    est = fit

    def near(key, tol, what, truth=truth):
        nonlocal errors
        v, ci = est[key]
        t = truth[key]
        ok = abs(v - t) <= tol
        print(f"{key}: {v:.5g} +-{ci:.2g} (truth {t:.5g}, |error| {abs(v - t):.3g} <= {tol:.3g}: "
              f"{what}) {'ok' if ok else 'FAIL'}")
        errors += not ok

    # Measured |error|: r_eff 0.25 % (default), 1.2 % (mismatch, 2 cm VSLAM noise); bound 2.5 %.
    near("effective_wheel_radius_m", 0.025 * truth["effective_wheel_radius_m"], "2.5 %, 2x measured")
    # Measured 0.8 % / 1.2 %; bound 3 %.
    near("icr_expansion", 0.03 * truth["icr_expansion"], "3 %, 2.5x measured")
    # The lateral slip is weakly identifiable from 1 s windows of 1-2 cm fixes (CI +-0.1..0.4):
    # the truth must lie inside the tool's own 95 % interval.
    near("lateral_slip_gain", est["lateral_slip_gain"][1], "inside the 95 % interval")
    if a.case == "lateral":
        # Measured |error| 0.006 / 0.002 / 0.001 (seeds 4-6, interval +-0.02); bound 0.02 (3x).
        # With the model's lateral speed of the wrong sign the fit gives -0.406.
        near("lateral_slip_gain", 0.02, "0.02, 3x measured")
    if a.case == "closed_loop":
        # The PI loop (kp 2, ki 8) makes the response faster than the drive's 0.15 s: without
        # the integrator tau / (1 + kp) = 0.05 s; measured 0.028 s. Its dead-zone compensation
        # (0.04) and integrator hide the drive's 0.05 rad/s dead zone: measured 0.
        tau = est["drive_time_constant_s"][0]
        dz = est["drive_dead_zone_rad_s"][0]
        ok = 0.01 <= tau <= 0.08 and dz <= 0.01
        print(f"closed loop: tau {tau:.4g} s in [0.01, 0.08], dead zone {dz:.4g} <= 0.01: "
              f"{'ok' if ok else 'FAIL'}")
        errors += not ok
    else:
        # Measured |error|: tau 0.15 % / 0.1 %, dead zone 3e-5 rad/s, accel limit 0.3 %.
        near("drive_time_constant_s", 0.02 * truth["drive_time_constant_s"], "2 %, 10x measured")
        near("drive_dead_zone_rad_s", 0.003, "0.003 rad/s, 100x measured")
    text = open(out_yaml).read()
    for key in ("platform:", "wheel_radius_m:", "half_track_m:", "dead_zone_rad_s:"):
        if key not in text:
            errors += 1
            print(f"FAIL: {key} missing from the YAML")

    if a.case == "two_pairs":
        # The left-out pair is named, and selected by its ports it is recovered in turn.
        expect("left out: POSE to other ports or from other senders: port 47611 from 127.0.0.13"
               in r.stdout, "the second pair's POSE stream is reported as left out")
        r2, est2 = identify(["--pose-port", "47611", "--wheel-port", "47612", "--command-port",
                             "47613"], "_second")
        expect(r2.returncode == 0 and "mixed streams" not in r2.stderr,
               f"the second pair by its ports: exit {r2.returncode}")
        if est2:
            est = est2
            # Its plant has 2 cm VSLAM noise like "mismatch": the same bounds.
            near("effective_wheel_radius_m", 0.025 * truth2["effective_wheel_radius_m"],
                 "second pair, 2.5 %", truth2)
            near("icr_expansion", 0.03 * truth2["icr_expansion"], "second pair, 3 %", truth2)

    # Bad inputs: a capture cut mid-record still fits (with a warning); garbage is 65; a missing
    # file 66; an output in a missing folder 73, before any fitting.
    if a.case == "default":
        # The fit beside the config's values: those of the --config given.
        cfg = os.path.join(a.work, "config.yaml")
        open(cfg, "w").write("platform: {wheel_radius_m: 0.51, half_track_m: 1.0, "
                             "dead_zone_rad_s: 0.07}\ndaemon: {pose_port: 47601}\n")
        out_json = os.path.join(a.work, "fit_config.json")
        r = run(["/usr/bin/python3", a.tool, pcap, "--config", cfg, "--json", out_json])
        shown = json.load(open(out_json)) if r.returncode == 0 else {}
        expect(shown and shown["effective_wheel_radius_m"]["config"] == 0.51
               and abs(shown["icr_expansion"]["config"] - 1.0 / 0.95) < 1e-12
               and shown["drive_dead_zone_rad_s"]["config"] == 0.07
               and shown["lateral_slip_gain"]["config"] is None,
               "the config's platform values beside the fit")
        expect(any(line.split()[:1] == ["effective_wheel_radius_m"] and line.split()[-1] == "0.51"
                   for line in r.stdout.splitlines()), "the printed table has the config column")
        # A 20 s log: the short-log warning (whatever the fit makes of it).
        short = os.path.join(a.work, "short.pcap")
        g = run([a.generator, short, str(seed), "20"] + params)
        r = run(["/usr/bin/python3", a.tool, short])
        print(r.stdout + r.stderr)
        expect(g.returncode == 0 and "warning: short log: 20.0 s of wheel speeds" in r.stderr,
               f"20 s log: the short-log warning (exit {r.returncode})")
        bad_cfg = os.path.join(a.work, "bad_config.yaml")
        open(bad_cfg, "w").write("daemon: {wheel_port: 70000}\n")
        r = run(["/usr/bin/python3", a.tool, pcap, "--config", bad_cfg])
        expect(r.returncode == 78 and "daemon.wheel_port" in r.stderr,
               f"a port out of range in the config: exit {r.returncode} (78) naming the key")
        data = open(pcap, "rb").read()
        cut = os.path.join(a.work, "cut.pcap")
        open(cut, "wb").write(data[: len(data) * 2 // 3 + 7])
        r = run(["/usr/bin/python3", a.tool, cut])
        ok = r.returncode == 0 and "cut short" in r.stderr
        print(f"truncated capture: exit {r.returncode}, warning {'cut short' in r.stderr}: "
              f"{'ok' if ok else 'FAIL'}")
        errors += not ok
        junk = os.path.join(a.work, "junk.pcap")
        open(junk, "wb").write(b"\x00" * 100)
        for args, code in (([junk], 65), ([os.path.join(a.work, "missing.pcap")], 66),
                           ([pcap, "--yaml", "/nonexistent/dir/p.yaml"], 73),
                           ([pcap, "--window-s", "nan"], 64)):
            r = run(["/usr/bin/python3", a.tool] + args)
            ok = r.returncode == code
            print(f"{args[-1]}: exit {r.returncode} (expected {code}): {'ok' if ok else 'FAIL'}")
            errors += not ok
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
