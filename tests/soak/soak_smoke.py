#!/usr/bin/python3
"""Smoke test of tools/soak: a short run (default 10 s) exits 0 and its report has every section
with numbers in it; the CSVs it writes are what tools/plot_results.py reads.

    soak_smoke.py --source-dir DIR --build-dir DIR [--duration-s S]

Without cyclictest installed the report must say so instead of printing its distribution.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

NUM = r"[0-9]+(\.[0-9]+)?"
failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--build-dir", required=True)
    ap.add_argument("--duration-s", type=float, default=10.0)
    args = ap.parse_args()
    out = tempfile.mkdtemp(prefix="skid-soak-smoke-")
    r = subprocess.run([os.path.join(args.source_dir, "tools/soak"), "--build-dir", args.build_dir,
                        "--duration-s", str(args.duration_s), "--out-dir", out],
                       capture_output=True, text=True, timeout=args.duration_s + 120)
    print(r.stdout)
    print(r.stderr, file=sys.stderr)
    check(r.returncode == 0, f"tools/soak exits 0 (got {r.returncode})")
    if r.returncode != 0:
        return 1
    rep = r.stdout
    check(open(os.path.join(out, "report.txt")).read() == rep, "report.txt holds the printed report")
    for section in ["Set-up:", "Missed command deadlines:", "Wake latency (deadline to wake-up):",
                    "Cycle time (wake to send):", "Overruns:", "Mode changes (", "Tracking ("]:
        check(section in rep, f"report has the section '{section}'")
    dist = rf"p50 +{NUM} +p99 +{NUM} +p99\.9 +{NUM} +max +{NUM} us"
    check(re.search(r"skid-nmpcd +" + dist, rep.split("Wake latency")[1].split("Cycle time")[0]) is not None,
          "daemon wake latency p50/p99/p99.9/max")
    if shutil.which("cyclictest"):
        check(re.search(r"cyclictest +" + dist, rep) is not None, "cyclictest p50/p99/p99.9/max beside it")
        check(re.search(rf"ratio p99 daemon / cyclictest {NUM}", rep) is not None, "the p99 ratio")
    else:
        check("cyclictest: not installed" in rep, "the report says cyclictest is not installed")
    check(re.search(r"skid-nmpcd +" + dist, rep.split("Cycle time")[1]) is not None,
          "cycle time p50/p99/p99.9/max")
    check(re.search(rf"share under 1 ms {NUM} %", rep) is not None, "share of cycles under 1 ms")
    check(re.search(rf"deadlines skipped \(no command sent\) {NUM}, cycles over 1 ms {NUM} of {NUM}", rep)
          is not None, "missed command deadlines counted")
    check(re.search(rf"daemon {NUM} \(deadlines skipped {NUM}\), simulator {NUM}", rep) is not None,
          "overruns of both loops")
    check(re.search(r"->\s+\w+\s+\(started\)", rep) is not None, "the start is among the mode changes")
    check(re.search(rf"position RMS {NUM} cm", rep) is not None, "position RMS")
    for csv in ["cycle_time_cdf.csv", "wake_latency_cdf.csv"] + (["cyclictest_cdf.csv"] if shutil.which("cyclictest") else []):
        p = os.path.join(out, csv)
        rows = open(p).read().splitlines() if os.path.exists(p) else []
        check(len(rows) > 2 and rows[0] == "t_us,share_faster" and abs(float(rows[-1].split(",")[1]) - 1.0) < 1e-6,
              f"{csv}: t_us,share_faster rising to 1 ({len(rows)} rows)")
    m = re.search(r"^plots: (.*)$", rep, re.M)
    check(m is not None and "cycle_time_cdf.png" in m.group(1) and "latency_histogram.png" in m.group(1),
          "both plots drawn" if m else "a plots line")
    if not failures:
        shutil.rmtree(out, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
