#!/usr/bin/python3
"""tools/plot_results.py against a synthetic run directory with known values (docs/plots.md).

  plot_results_test.py --source-dir DIR [--keep]

The run is a circle of radius 10 m driven 4 cm outside the reference: the position error and the
cross-track error are 4 cm throughout, so the RMS the report computes must be 4 cm (within 1 %).
The daemon summary states 7 overruns, p99 480 us, three mode changes and one mission result;
the page must show those numbers. A malformed daemon.json must give exit 65 naming the file.
Exit 0 when every check passes, 1 otherwise (each failure is printed).
"""
import argparse
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile

RADIUS_M, OFFSET_M, SPEED_MPS, DURATION_S, DT_S = 10.0, 0.04, 0.5, 40.0, 0.02
OVERRUNS, P99_US, MAX_US, CYCLES = 7, 480, 1830, 40000
SIM_HEADER = ("time_s,ref_time_s,ref_x,ref_y,ref_alpha,true_x,true_y,true_alpha,meas_x,meas_y,"
              "meas_alpha,cmd_right,cmd_left,mode,braking,wheel_right,wheel_left,pos_err_m,"
              "pos_err_measured_m,heading_err_rad,vel_err_mps,ref_time_clock_s,schedule_lag_s")
REPORT_FIGURES = ["cycle_time_tail.png", "cycle_time_cdf.png", "track_path.png",
                  "track_errors.png", "wheels.png"]

failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)
    return ok


def write_sim_csv(path):
    """Counter-clockwise circle; the true pose 4 cm outward (to the right of the heading), STOP on
    the wire for the last 2 s."""
    n = int(round(DURATION_S / DT_S))
    with open(path, "w") as f:
        f.write(SIM_HEADER + "\n")
        for i in range(n + 1):
            t = i * DT_S
            th = SPEED_MPS * t / RADIUS_M
            alpha = th + math.pi / 2
            rx, ry = RADIUS_M * math.cos(th), RADIUS_M * math.sin(th)
            r_out = RADIUS_M + OFFSET_M
            tx, ty = r_out * math.cos(th), r_out * math.sin(th)
            mode = "STOP" if t > DURATION_S - 2.0 else "RUN"
            f.write(",".join([f"{t:.4f}", f"{t:.4f}", f"{rx:.6f}", f"{ry:.6f}", f"{alpha:.6f}",
                              f"{tx:.6f}", f"{ty:.6f}", f"{alpha:.6f}", f"{tx:.6f}", f"{ty:.6f}",
                              f"{alpha:.6f}", "0.45", "0.55", mode, "0", "0.44", "0.56",
                              f"{OFFSET_M:.6f}", f"{OFFSET_M:.6f}", "0", "0", f"{t:.4f}", "0"])
                     + "\n")


def daemon_summary(with_cdf=True):
    # A CDF that reaches p99 at 480 us and its end at the max: shares at the 1 us bins.
    cdf = [[100, 0.2], [120, 0.5], [300, 0.9], [P99_US, 0.99], [900, 0.999], [MAX_US, 1.0]]
    return {"solver_backend": "rti", "solver_threading": "sync", "trajectory": "circle",
            "cycles": CYCLES, "overruns": OVERRUNS, "skipped_deadlines": 2,
            "cycle_time_us": {"median": 120, "p99": P99_US, "p999": 900, "max": MAX_US},
            "share_under_1ms": 0.9998,
            "cdf_us": {"cycle_time": cdf if with_cdf else [], "wake_latency": []},
            "mode_changes": [
                {"time_s": 1.0, "from": "WAIT_DATA", "to": "RUN", "reason": "started",
                 "trajectory_time_s": 0.0, "wheel_age_s": 0.001},
                {"time_s": 20.0, "from": "RUN", "to": "DECEL", "reason": "wheel_speeds_late",
                 "trajectory_time_s": 19.0, "wheel_age_s": 0.05},
                {"time_s": 21.0, "from": "DECEL", "to": "RUN", "reason": "wheel_speeds_resumed",
                 "trajectory_time_s": 19.5, "wheel_age_s": 0.001}],
            "missions": [{"mission_id": "m-17", "outcome": "completed", "by": "operator",
                          "detail": "", "time_s": 40.0}]}


def write_run(run_dir):
    os.makedirs(run_dir)
    write_sim_csv(os.path.join(run_dir, "sim.csv"))
    d = daemon_summary()
    with open(os.path.join(run_dir, "daemon.json"), "w") as f:
        json.dump(d, f)
    result = {"trajectories": [{"name": "circle", "position_error_m":
                                {"avg": OFFSET_M, "rms": OFFSET_M, "max": OFFSET_M}}],
              "daemon": d, "simulator": {}}
    with open(os.path.join(run_dir, "result.json"), "w") as f:
        json.dump(result, f)


def png_size(path):
    """(width, height) from the IHDR chunk, or None when the file is no PNG."""
    with open(path, "rb") as f:
        head = f.read(24)
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return struct.unpack(">II", head[16:24])


def check_pngs(out_dir, names, what):
    for name in names:
        p = os.path.join(out_dir, name)
        size = png_size(p) if os.path.isfile(p) and os.path.getsize(p) > 0 else None
        check(size is not None and size[0] >= 200 and size[1] >= 200,
              f"{what}: {name} is a non-empty PNG of at least 200x200 (got {size})")


def cell(page, ident):
    m = re.search(rf'<td id="{ident}">([^<]*)</td>', page)
    return m.group(1) if m else None


def close_to(text, want, rel=0.01):
    try:
        return abs(float(text) - want) <= rel * abs(want)
    except (TypeError, ValueError):
        return False


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--keep", action="store_true", help="keep the scratch folder")
    args = ap.parse_args()
    tool = os.path.join(args.source_dir, "tools", "plot_results.py")
    tmp = tempfile.mkdtemp(prefix="plot_results_test.")
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=os.path.join(tmp, "mpl"))

    def run(*argv):
        r = subprocess.run([sys.executable, tool, *argv], capture_output=True, text=True, env=env,
                           timeout=300)
        return r.returncode, r.stdout, r.stderr

    try:
        run_dir = os.path.join(tmp, "run")
        write_run(run_dir)

        # The report page of a whole run directory.
        rc, out, err = run("--report", run_dir)
        check(rc == 0, f"--report exits 0 (got {rc}; stderr: {err.strip()[-300:]})")
        report_dir = os.path.join(run_dir, "report")
        check_pngs(report_dir, REPORT_FIGURES, "--report")
        index = os.path.join(report_dir, "index.html")
        page = open(index).read() if os.path.isfile(index) else ""
        check(bool(page), "--report writes report/index.html")
        for name in REPORT_FIGURES:
            check(f'src="{name}"' in page, f"index.html shows {name}")
        want_cm = 100.0 * OFFSET_M
        check(close_to(cell(page, "pos_rms_cm"), want_cm),
              f"position RMS {cell(page, 'pos_rms_cm')} cm is the known {want_cm} cm within 1 %")
        check(close_to(cell(page, "cross_rms_cm"), want_cm),
              f"cross-track RMS {cell(page, 'cross_rms_cm')} cm is {want_cm} cm within 1 %")
        along = cell(page, "along_rms_cm")
        check(along is not None and re.fullmatch(r"[0-9.]+", along) is not None
              and float(along) < 0.01 * want_cm,
              f"along-track RMS {cell(page, 'along_rms_cm')} cm is about 0 (the offset is sideways)")
        check(cell(page, "overruns") == str(OVERRUNS), f"overruns {cell(page, 'overruns')} == {OVERRUNS}")
        check(cell(page, "cycle_p99_us") == str(P99_US),
              f"cycle p99 {cell(page, 'cycle_p99_us')} == {P99_US}")
        check(cell(page, "cycle_max_us") == str(MAX_US),
              f"cycle max {cell(page, 'cycle_max_us')} == {MAX_US}")
        mc = cell(page, "mode_changes") or ""
        check(mc.startswith("3:") and "wheel_speeds_late" in mc, f"mode changes: 3, named ({mc[:80]})")
        ms = cell(page, "missions") or ""
        check("m-17: completed" in ms, f"mission result shown ({ms})")
        check("rti sync" in page and "trajectory circle" in page, "title block names trajectory and backend")
        check(re.search(r"git [0-9a-f]{7,}|git unknown", page) is not None, "title block has a git revision")

        # The mode bands: the daemon's DECEL from 20 s to 21 s after its start, its first RUN at
        # 1 s, which is the log's first row (0 s): the band is at 19..20 s of the log.
        sys.path.insert(0, os.path.join(args.source_dir, "tools"))
        import plot_results
        sim = plot_results.read_sim_csv(os.path.join(run_dir, "sim.csv"))
        bands, src = plot_results.mode_bands(sim, daemon_summary())
        check(src == "daemon summary" and len(bands) == 1 and bands[0][2] == "DECEL"
              and abs(bands[0][0] - 19.0) < 1e-6 and abs(bands[0][1] - 20.0) < 1e-6,
              f"mode bands from the daemon summary, aligned at the first RUN ({bands})")
        bands, src = plot_results.mode_bands(sim, None)
        check(src == "sim.csv mode column" and [b[2] for b in bands] == ["STOP"]
              and abs(bands[0][0] - (DURATION_S - 2.0 + DT_S)) < 1e-6,
              f"without a daemon summary the CSV's mode column gives the bands ({bands})")

        # The tail figure itself: kept open (plt.close patched) and read back.
        kept = []
        real_close = plot_results.plt.close
        plot_results.plt.close = lambda f=None: kept.append(f) if hasattr(f, "axes") else real_close(f)
        try:
            series = plot_results.cycle_series_from_json("daemon.json", daemon_summary(), "d")
            plot_results.plot_tail(series, tmp)
            plot_results.plot_track(sim, {}, tmp)
        finally:
            plot_results.plt.close = real_close
        ax = kept[0].axes[0]
        deadline = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [1000.0, 1000.0]]
        check(ax.get_xscale() == "log" and ax.get_yscale() == "log",
              "tail: both axes logarithmic")
        check(len(deadline) == 1, "tail: the 1 ms deadline is a vertical line at 1000 us")
        check(f"overruns) {OVERRUNS} of {CYCLES} cycles" in ax.get_title(),
              f"tail: the title states the overruns ({ax.get_title()!r})")
        insets = kept[1].axes[0].child_axes
        check(len(insets) == 1 and insets[0].get_xlim()[1] - insets[0].get_xlim()[0] < 1.0,
              "path: one zoomed inset (under 1 m wide)")
        for f in kept:
            real_close(f)

        # --out elsewhere.
        other = os.path.join(tmp, "elsewhere")
        rc, _, err = run("--report", run_dir, "--out", other)
        check(rc == 0 and os.path.isfile(os.path.join(other, "index.html")),
              f"--report --out DIR writes there (rc {rc})")

        # --cdf of the daemon's summary (the README says it reads it).
        cdf_out = os.path.join(tmp, "cdf")
        rc, _, err = run("--cdf", os.path.join(run_dir, "daemon.json"), "--out", cdf_out)
        check(rc == 0, f"--cdf daemon.json exits 0 (got {rc}; {err.strip()[-300:]})")
        check_pngs(cdf_out, ["cycle_time_cdf.png", "cycle_time_tail.png"], "--cdf daemon.json")

        # Percentiles only (an empty CDF), and skid-eval's summary: points, exit 0.
        pct = os.path.join(tmp, "pct.json")
        with open(pct, "w") as f:
            json.dump(daemon_summary(with_cdf=False), f)
        ev = os.path.join(tmp, "eval.json")
        with open(ev, "w") as f:
            json.dump({"trajectories": [{"name": "circle", "cycles": 60000, "cycle_time_us":
                                         {"median": 90, "p99": 300, "p999": 700, "max": 1200}}]}, f)
        pct_out = os.path.join(tmp, "pct")
        rc, _, err = run("--cdf", pct + "=percentiles", "--cdf", ev, "--out", pct_out)
        check(rc == 0, f"--cdf of percentile-only summaries exits 0 (got {rc}; {err.strip()[-300:]})")
        check_pngs(pct_out, ["cycle_time_cdf.png", "cycle_time_tail.png"], "--cdf percentiles")

        # The older use: a skid-sim log through --log-csv.
        log_out = os.path.join(tmp, "log")
        rc, _, err = run("--log-csv", os.path.join(run_dir, "sim.csv"), "--out", log_out)
        check(rc == 0, f"--log-csv sim.csv still exits 0 (got {rc}; {err.strip()[-300:]})")
        check_pngs(log_out, ["path_sim.png", "error_sim.png"], "--log-csv")

        # Missing inputs: the page says what is skipped, no traceback.
        part = os.path.join(tmp, "partial")
        os.makedirs(part)
        shutil.copy(os.path.join(run_dir, "daemon.json"), part)
        rc, _, err = run("--report", part)
        ppage = open(os.path.join(part, "report", "index.html")).read() \
            if os.path.isfile(os.path.join(part, "report", "index.html")) else ""
        check(rc == 0 and "Traceback" not in err, f"--report without sim.csv exits 0 (got {rc})")
        check("no sim.csv" in ppage and 'src="track_path.png"' not in ppage,
              "the page notes the skipped tracking figures and shows none of them")
        check('src="cycle_time_tail.png"' in ppage, "the cycle-time figure is still there")

        # A malformed daemon.json: 65, the file named, no traceback.
        bad = os.path.join(tmp, "bad")
        shutil.copytree(run_dir, bad, ignore=shutil.ignore_patterns("report"))
        bad_json = os.path.join(bad, "daemon.json")
        with open(bad_json, "w") as f:
            f.write('{"cycles": 10, "overruns": ')
        rc, _, err = run("--report", bad)
        check(rc == 65 and bad_json in err and "Traceback" not in err,
              f"--report with a malformed daemon.json exits 65 naming it (rc {rc}; {err.strip()})")
        check(not os.path.exists(os.path.join(bad, "report", "index.html")),
              "no page is written for a malformed run directory")
        rc, _, err = run("--cdf", bad_json, "--out", os.path.join(tmp, "badcdf"))
        check(rc == 65 and bad_json in err and "Traceback" not in err,
              f"--cdf of a malformed daemon.json exits 65 naming it (rc {rc}; {err.strip()})")
        # Valid JSON with a wrong shape is bad data too.
        with open(bad_json, "w") as f:
            json.dump({"cycles": 10, "cycle_time_us": {"median": "fast"}, "mode_changes": []}, f)
        rc, _, err = run("--report", bad)
        check(rc == 65 and bad_json in err and "Traceback" not in err,
              f"--report with a non-numeric percentile exits 65 naming the file (rc {rc}; {err.strip()})")
        # A malformed sim.csv names itself too.
        shutil.copy(os.path.join(run_dir, "daemon.json"), bad_json)
        bad_csv = os.path.join(bad, "sim.csv")
        with open(bad_csv, "w") as f:
            f.write(SIM_HEADER + "\n1,2,3\n")
        rc, _, err = run("--report", bad)
        check(rc == 65 and bad_csv in err and "Traceback" not in err,
              f"--report with a cut sim.csv exits 65 naming it (rc {rc}; {err.strip()})")
    finally:
        if args.keep:
            print(f"scratch folder kept: {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"{len(failures)} failure(s)" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
