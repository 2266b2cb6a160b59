#!/usr/bin/python3
"""skid-identify against captures of the simulated plant with known parameters (ctest identify_*).

Debian's /usr/bin/python3 with python3-numpy. Each case writes a 180 s capture with
make_identify_log (the simulated plant, src/plant.cpp), runs tools/skid-identify on it and checks
the recovered parameters against the truth the generator printed. Tolerances are set from
measurement (seeds 1-3, this file's cases), with the margin written beside each.
"""
import argparse
import json
import os
import subprocess
import sys

# Plant settings per case. "open loop": the low-level PI loop switched off (feed-forward only),
# so the wheel response seen from the setpoint is the drive itself: tau, dead zone and the
# acceleration limit are the plant's own numbers.
OPEN_LOOP = ["vel_kp=0", "vel_ki=0", "dead_zone_compensation_rad_s=0"]
CASES = {
    "default": (1, OPEN_LOOP),
    # The mismatched platform: radius -4 %, ICR expansion 1.5, lateral slip 0.15, a slow
    # drive with a wide dead zone, and twice the VSLAM noise.
    "mismatch": (2, OPEN_LOOP + ["wheel_radius_m=0.48", "icr_expansion=1.5",
                                 "lateral_slip_gain=0.15", "drive_time_constant_s=0.3",
                                 "drive_dead_zone_rad_s=0.08", "vslam_position_noise_m=0.02"]),
    # The default plant with its PI wheel loop: the drive fit sees the closed loop.
    "closed_loop": (3, []),
    # A large lateral slip seen through precise fixes (docs/identification.md: it needs both to
    # be identifiable): its value, sign included, is recovered, not only an interval around it.
    "lateral": (4, OPEN_LOOP + ["lateral_slip_gain=0.4", "vslam_position_noise_m=0.002",
                                "vslam_heading_noise_rad=0.0005"]),
}


def fail(msg):
    print("FAIL: " + msg)
    return 1


def run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)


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
    out_json, out_yaml = os.path.join(a.work, "fit.json"), os.path.join(a.work, "platform.yaml")
    r = run(["/usr/bin/python3", a.tool, pcap, "--json", out_json, "--yaml", out_yaml,
             "--residuals-csv", os.path.join(a.work, "residuals.csv")])
    print(r.stdout + r.stderr)
    if r.returncode != 0:
        return fail(f"skid-identify exited {r.returncode}")
    est = {k: (v["estimate"], v["ci95"]) for k, v in json.load(open(out_json)).items()}
    errors = 0

    def near(key, tol, what):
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

    # Bad inputs: a capture cut mid-record still fits (with a warning); garbage is 65; a missing
    # file 66; an output in a missing folder 73, before any fitting.
    if a.case == "default":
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
