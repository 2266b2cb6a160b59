#!/usr/bin/python3
"""Plots of skid-nmpc results (Debian's python3-matplotlib and python3-numpy).

  tools/plot_results.py --log-csv eval.csv --out plots/
      per trajectory of skid-eval's --log-csv (skid-sim's: one run, named after the file):
        path_<name>.png   reference, true and measured path (x-y, metres)
        error_<name>.png  position error against ground truth and against the measured pose
  tools/plot_results.py --cdf rti.csv=RTI --cdf ipopt.csv=Ipopt --out plots/
      cycle_time_cdf.png  the paper's "share of cycles faster than t" curve, one line per file
      (LatencyHistogram::cdf_csv: `t_us,share_faster`), labelled LABEL or the file name; a
      skid-bench --csv file (`backend,t_us,share_faster`) gives one line per backend;
      --cycle-cdf adds the cycle_us column of each --log-csv trajectory.
  tools/plot_results.py --hist wake_latency_cdf.csv=daemon --hist cyclictest_cdf.csv=cyclictest --out plots/
      latency_histogram.png  share of samples per log-spaced latency bin (log-log), one line per
      file; the files are `t_us,share_faster` (tools/soak writes the daemon's wake latency and
      cyclictest's in that form).

  tools/plot_results.py --residuals res.csv --out plots/
      identify_residuals.png  skid-identify's residuals over time (kinematic windows: x, y,
      heading; drive: speed error per side), from its --residuals-csv (`time_s,fit,r0,r1,r2`)

  tools/plot_results.py --cdf daemon.json --out plots/
      a summary JSON (skid-nmpcd --summary-json, skid-eval's, run-e2e --json) as a --cdf input:
      its cdf_us.cycle_time, or only its percentiles (median, p99, p99.9, max) drawn as points;
      every --cdf call also writes
      cycle_time_tail.png  share of cycles slower than t (log-log), the 1 ms deadline marked,
      the overruns in the title.
  tools/plot_results.py --report RUN_DIR [--out RUN_DIR/report] [--config FILE]...
      a run directory (tools/run-e2e --out-dir, tools/soak: daemon.json, sim.csv, result.json,
      cycle_time_cdf.csv) as index.html with a summary table and cycle_time_tail.png,
      cycle_time_cdf.png, track_path.png, track_errors.png, wheels.png (docs/plots.md); a
      missing input skips its figures with a note on the page.

All kinds but --report can be given in one call. Exit codes: 0 ok, 64 bad usage, 65 bad data, 66 missing file.
"""
import argparse
import csv
import math
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

EX_USAGE, EX_DATAERR, EX_NOINPUT = 64, 65, 66
CONTROL_CYCLE_US = 1000.0  # the paper's 1 kHz cycle, drawn as a marker on the CDF plot

# Columns of the closed-loop log used here (src/daemon_core/closed_loop.cpp closed_loop_csv_header()).
LOG_COLUMNS = ["trajectory", "time_s", "ref_x", "ref_y", "true_x", "true_y", "meas_x", "meas_y",
               "pos_err_m", "pos_err_measured_m"]
OPTIONAL_LOG_COLUMNS = ["cycle_us"]  # for --cycle-cdf


class DataError(Exception):
    pass


def open_input(path):
    try:
        return open(path, newline="")
    except OSError as e:
        print(f"plot_results: cannot read {path}: {e.strerror}", file=sys.stderr)
        sys.exit(EX_NOINPUT)


def read_log(path):
    """{trajectory: {column: np.array}} in file order of the trajectories."""
    with open_input(path) as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None:
            raise DataError(f"{path}: empty file")
        header = [h.strip() for h in header]
        # skid-sim's log has no trajectory column: the file is one run, named after the file.
        run_name = None if "trajectory" in header else os.path.splitext(os.path.basename(path))[0]
        missing = [c for c in LOG_COLUMNS
                   if c not in header and not (c == "trajectory" and run_name)]
        if missing:
            raise DataError(f"{path}: missing column(s) {', '.join(missing)} "
                            f"(expected skid-eval --log-csv output)")
        cols_used = LOG_COLUMNS + [c for c in OPTIONAL_LOG_COLUMNS if c in header]
        idx = {c: header.index(c) for c in cols_used if c in header}
        rows = {}
        for lineno, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise DataError(f"{path}:{lineno}: {len(row)} fields, header has {len(header)}")
            name = run_name or row[idx["trajectory"]]
            cols = rows.setdefault(name, {c: [] for c in cols_used[1:]})
            for c in cols_used[1:]:
                try:
                    cols[c].append(float(row[idx[c]]))
                except ValueError:
                    raise DataError(f"{path}:{lineno}: column {c}: not a number: "
                                    f"{row[idx[c]]!r}") from None
    if not rows:
        raise DataError(f"{path}: no data rows")
    return {name: {c: np.asarray(v) for c, v in cols.items()} for name, cols in rows.items()}


def read_cdf(path):
    """[(series, t_us, share_faster)] from LatencyHistogram::cdf_csv output (`t_us,share_faster`,
    one series named "") or skid-bench --csv (`backend,t_us,share_faster`, one per backend)."""
    with open_input(path) as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        if header == ["t_us", "share_faster"]:
            keyed = False
        elif len(header) == 3 and header[1:] == ["t_us", "share_faster"]:
            keyed = True
        else:
            raise DataError(f"{path}: header must be t_us,share_faster or "
                            f"<series>,t_us,share_faster; got {','.join(header)}")
        series = {}
        for lineno, row in enumerate(reader, start=2):
            if not row:
                continue
            key = row[0] if keyed else ""
            vals = row[1:] if keyed else row
            try:
                t, share = float(vals[0]), float(vals[1])
            except (ValueError, IndexError):
                raise DataError(f"{path}:{lineno}: expected two numbers, got {row}") from None
            series.setdefault(key, ([], []))
            series[key][0].append(t)
            series[key][1].append(share)
    if not series:
        raise DataError(f"{path}: no data rows (no cycles recorded?)")
    out = []
    for key, (t, share) in series.items():
        t, share = np.asarray(t), np.asarray(share)
        if (np.any(np.diff(t) < 0) or np.any(np.diff(share) < -1e-12)
                or np.any((share < 0) | (share > 1 + 1e-9))):
            raise DataError(f"{path}: {key + ': ' if key else ''}t_us and share_faster must rise "
                            f"monotonically, share within [0, 1]")
        out.append((key, t, share))
    return out


def empirical_cdf(samples_us):
    """(t_us, share of samples <= t_us) at every sample, like cdf_csv at 1 us resolution."""
    t = np.sort(samples_us)
    return t, np.arange(1, t.size + 1) / t.size


def safe_name(name):
    """A file-name part for a trajectory name that may be a path (config/trajectories/bump.csv)."""
    base = os.path.splitext(os.path.basename(name))[0] or "trajectory"
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", base)


def rms(a):
    return math.sqrt(float(np.mean(a * a))) if a.size else float("nan")


def plot_path(name, d, out_dir):
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(d["ref_x"], d["ref_y"], "k--", lw=1.2, label="reference")
    ax.plot(d["true_x"], d["true_y"], "C0-", lw=1.5, zorder=3, label="true (ground truth)")
    ax.plot(d["meas_x"], d["meas_y"], "C1-", lw=0.8, alpha=0.7, label="measured (estimate)")
    ax.plot(d["ref_x"][:1], d["ref_y"][:1], "ko", ms=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{name}: path ({d['time_s'][-1] - d['time_s'][0]:.1f} s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    path = os.path.join(out_dir, f"path_{safe_name(name)}.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_error(name, d, out_dir):
    fig, ax = plt.subplots(figsize=(9, 4))
    t = d["time_s"]
    e_true_cm = 100.0 * d["pos_err_m"]
    e_meas_cm = 100.0 * d["pos_err_measured_m"]
    ax.plot(t, e_true_cm, "C0-", lw=1.2, zorder=3,  # on top of the noisier measured error
            label=f"against ground truth (RMS {rms(e_true_cm):.2f} cm, max {e_true_cm.max():.2f})")
    ax.plot(t, e_meas_cm, "C1-", lw=0.8, alpha=0.8,
            label=f"against measured pose (RMS {rms(e_meas_cm):.2f} cm)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [cm]")
    ax.set_title(f"{name}: position error")
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=9)
    path = os.path.join(out_dir, f"error_{safe_name(name)}.png")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def finish_latency_plot(fig, ax, title, legend_loc, out_dir, file_name):
    """The 1 ms marker, grid, legend and title of the latency figures; writes the PNG."""
    ax.axvline(CONTROL_CYCLE_US, color="k", ls=":", lw=1.0, label="1 ms control cycle")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc=legend_loc, fontsize=9)
    ax.set_title(title)
    path = os.path.join(out_dir, file_name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_cdf(curves, out_dir, log_x, points=()):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, (t_us, share) in curves:
        # A step curve from (first edge, 0): share is "faster than t" at each bin's upper edge.
        ax.step(np.concatenate(([t_us[0]], t_us)), 100.0 * np.concatenate(([0.0], share)),
                where="post", lw=1.5, label=label)
    for label, (t_us, share) in points:
        # A summary with percentiles only: the known points, no curve between them is claimed.
        ax.plot(t_us, 100.0 * share, "o:", ms=5, label=f"{label} (percentiles only)")
    if log_x:
        ax.set_xscale("log")
    ax.set_xlabel("cycle time t [us]")
    ax.set_ylabel("share of cycles faster than t [%]")
    ax.set_ylim(0.0, 101.0)
    return finish_latency_plot(fig, ax, "Share of cycles faster than t", "lower right", out_dir,
                               "cycle_time_cdf.png")


def plot_hist(curves, out_dir):
    """Histogram from cumulative shares: the share in each of 20 log-spaced bins per decade."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    hi = max(t[-1] for _, (t, _) in curves)
    edges = np.logspace(0.0, math.log10(max(hi, 10.0)) + 0.05, int(20 * (math.log10(max(hi, 10.0)) + 0.05)) + 1)
    for label, (t_us, share) in curves:
        # share_faster at each edge: the last recorded share at or below it (a step function).
        idx = np.searchsorted(t_us, edges, side="right") - 1
        at = np.where(idx >= 0, share[np.clip(idx, 0, None)], 0.0)
        per_bin = np.diff(at)
        ax.stairs(np.where(per_bin > 0, 100.0 * per_bin, np.nan), edges, lw=1.5, label=label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("latency [us]")
    ax.set_ylabel("share of samples per bin [%]")
    return finish_latency_plot(fig, ax, "Latency histogram", "upper right", out_dir,
                               "latency_histogram.png")


def plot_residuals(path, out_dir):
    rows = {}
    with open_input(path) as f:
        r = csv.DictReader(f)
        if r.fieldnames is None or not {"time_s", "fit", "r0", "r1", "r2"} <= set(r.fieldnames):
            raise DataError(f"{path}: not a skid-identify --residuals-csv (time_s,fit,r0,r1,r2)")
        for row in r:
            try:
                rows.setdefault(row["fit"], []).append(
                    [float(row["time_s"]), float(row["r0"]), float(row["r1"]), float(row["r2"])])
            except (TypeError, ValueError):
                raise DataError(f"{path}:{r.line_num}: not a number") from None
    if not rows:
        raise DataError(f"{path}: no residuals")
    fig, (ax_k, ax_d) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    k = np.array(rows.get("kinematics", [[0, 0, 0, 0]]))
    ax_k.plot(k[:, 0], 100 * k[:, 1], ".", ms=3, label="x [cm]")
    ax_k.plot(k[:, 0], 100 * k[:, 2], ".", ms=3, label="y [cm]")
    ax_k.plot(k[:, 0], np.degrees(k[:, 3]), ".", ms=3, label="heading [deg]")
    ax_k.set_ylabel("window end error")
    ax_k.legend(fontsize=8)
    for name, d in sorted(rows.items()):
        if name.startswith("drive"):
            d = np.array(d)
            ax_d.plot(d[:, 0], d[:, 1], lw=0.6, label=name)
    ax_d.set_ylabel("wheel speed error [rad/s]")
    ax_d.set_xlabel("capture time [s]")
    ax_d.legend(fontsize=8)
    for ax in (ax_k, ax_d):
        ax.grid(True, alpha=0.3)
    fig.suptitle("skid-identify residuals")
    out = os.path.join(out_dir, "identify_residuals.png")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


# ---- JSON summaries (skid-nmpcd --summary-json, skid-eval / skid-sim --summary-json, run-e2e --json)

def read_json(path):
    """The parsed file; a file that is no JSON object is bad data (65) naming the file."""
    import json
    with open_input(path) as f:
        try:
            obj = json.load(f)
        except (ValueError, UnicodeDecodeError) as e:
            raise DataError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(obj, dict):
        raise DataError(f"{path}: expected a JSON object (a summary), got {type(obj).__name__}")
    return obj


def is_json_file(path):
    """A .json name, or a file whose first non-blank byte opens an object."""
    if path.lower().endswith(".json"):
        return True
    try:
        with open(path, "rb") as f:
            return f.read(64).lstrip().startswith(b"{")
    except OSError:
        return False


def daemon_part(obj):
    """The daemon's summary inside obj: obj itself, or run-e2e --json's `daemon`; else None."""
    if isinstance(obj.get("daemon"), dict):
        return obj["daemon"]
    if "cycle_time_us" in obj and "mode_changes" in obj:
        return obj
    return None


def number(path, where, v):
    """v as a float; null (a non-finite number in the summary) as nan; anything else is bad data."""
    if v is None:
        return float("nan")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise DataError(f"{path}: {where}: expected a number, got {v!r}")
    return float(v)


def percentile_points(path, where, ct, cycles):
    """(t_us, share slower) at the summary's percentiles: the survival curve's only known points.
    The maximum is one cycle in `cycles` (unknown: left out)."""
    if not isinstance(ct, dict):
        raise DataError(f"{path}: {where}: expected {{median, p99, p999, max}}")
    pts = [(number(path, f"{where}.{k}", ct[k]), s)
           for k, s in (("median", 0.5), ("p99", 0.01), ("p999", 0.001)) if k in ct]
    if "max" in ct and cycles and cycles > 0:
        pts.append((number(path, f"{where}.max", ct["max"]), 1.0 / cycles))
    pts = [(t, s) for t, s in pts if math.isfinite(t) and t > 0]
    if not pts:
        raise DataError(f"{path}: {where}: no cycle-time percentiles")
    t, s = zip(*sorted(pts))
    return np.asarray(t), np.asarray(s)


def cycle_series_from_json(path, obj, label):
    """[{label, t_us, share_faster or None, slower_points or None, overruns, cycles}] of a summary.

    The daemon's summary has the full CDF (`cdf_us.cycle_time`, docs/daemon.md "Summary");
    skid-eval's has only percentiles per trajectory, so those are the curve's points."""
    out = []
    d = daemon_part(obj)
    if d is not None:
        cycles = d.get("cycles")
        cycles = number(path, "cycles", cycles) if cycles is not None else None
        overruns = d.get("overruns")
        overruns = int(number(path, "overruns", overruns)) if overruns is not None else None
        cdf = (d.get("cdf_us") or {}).get("cycle_time") if isinstance(d.get("cdf_us"), dict) else None
        entry = {"label": label, "overruns": overruns, "cycles": cycles,
                 "share_faster": None, "slower_points": None}
        if cdf:
            try:
                arr = np.asarray(cdf, dtype=float)
            except (TypeError, ValueError):
                raise DataError(f"{path}: cdf_us.cycle_time: expected [[t_us, share], ...]") from None
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise DataError(f"{path}: cdf_us.cycle_time: expected [[t_us, share], ...]")
            t, share = arr[:, 0], arr[:, 1]
            if (np.any(np.diff(t) < 0) or np.any(np.diff(share) < -1e-12)
                    or np.any((share < 0) | (share > 1 + 1e-9))):
                raise DataError(f"{path}: cdf_us.cycle_time: t_us and share must rise, share in [0, 1]")
            entry["t_us"], entry["share_faster"] = t, share
        elif "cycle_time_us" in d:
            entry["t_us"], entry["slower_points"] = percentile_points(
                path, "cycle_time_us", d["cycle_time_us"], cycles)
        else:
            raise DataError(f"{path}: no cycle_time_us or cdf_us.cycle_time")
        out.append(entry)
        return out
    trajs = obj.get("trajectories")
    if isinstance(trajs, list) and trajs:
        for i, tr in enumerate(trajs):
            if not isinstance(tr, dict) or "cycle_time_us" not in tr:
                raise DataError(f"{path}: trajectories[{i}]: no cycle_time_us")
            cycles = number(path, f"trajectories[{i}].cycles", tr["cycles"]) if "cycles" in tr else None
            name = str(tr.get("name", i))
            t, s = percentile_points(path, f"trajectories[{i}].cycle_time_us",
                                     tr["cycle_time_us"], cycles)
            out.append({"label": f"{label}: {name}" if len(trajs) > 1 else f"{label} ({name})",
                        "t_us": t, "slower_points": s, "share_faster": None,
                        "overruns": None, "cycles": cycles})
        return out
    raise DataError(f"{path}: neither a skid-nmpcd summary (cycle_time_us, mode_changes) nor a "
                    f"skid-eval summary (trajectories)")


def plot_tail(series, out_dir, file_name="cycle_time_tail.png"):
    """Share of cycles slower than t on a log axis: the tail the median hides."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    floor = 1.0
    notes = []
    for s in series:
        t = s["t_us"]
        if s["share_faster"] is not None:
            slower = 1.0 - s["share_faster"]
            # The last bins have nothing slower (0 on a log axis): the slowest cycle is drawn at
            # one cycle's share, the resolution of the count.
            n = s["cycles"] if s["cycles"] and s["cycles"] > 0 else None
            lowest = 1.0 / n if n else max(float(np.min(slower[slower > 0], initial=1e-6)), 1e-9)
            slower = np.maximum(slower, lowest)
            ax.step(t, 100.0 * slower, where="post", lw=1.5, label=s["label"])
        else:
            slower = s["slower_points"]
            ax.plot(t, 100.0 * slower, "o-", lw=1.2, ms=5,
                    label=f"{s['label']} (percentiles only)")
            notes.append("percentiles only: median, p99, p99.9, max")
            lowest = float(slower.min())
        floor = min(floor, lowest)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(100.0 * floor / 3.0, 150.0)
    ax.set_xlabel("cycle time t [us]")
    ax.set_ylabel("share of cycles slower than t [%]")
    over = [s for s in series if s["overruns"] is not None]
    title = "Cycle-time tail"
    if over:
        def misses(s):
            of = f" of {int(s['cycles'])} cycles" if s["cycles"] else ""
            return f"{s['label']} {s['overruns']}{of}" if len(over) > 1 else f"{s['overruns']}{of}"
        title += ": deadline misses (overruns) " + ", ".join(misses(s) for s in over)
    if notes:
        title += f"\n({notes[0]}: the survival curve's only known points)"
    ax.axvline(CONTROL_CYCLE_US, color="r", ls="--", lw=1.2, label="1 ms deadline")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=9)
    ax.set_title(title, fontsize=10)
    path = os.path.join(out_dir, file_name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---- skid-sim --log-csv (programs/skid-sim/sim_loop.cpp writes one row per logged step while tracking)

SIM_COLUMNS = ["time_s", "ref_x", "ref_y", "ref_alpha", "true_x", "true_y", "true_alpha",
               "cmd_right", "cmd_left", "mode", "wheel_right", "wheel_left"]


def read_sim_csv(path):
    """{column: np.array} of a skid-sim log; `mode` stays text (HOLD, RUN, STOP on the wire)."""
    with open_input(path) as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        if not header:
            raise DataError(f"{path}: empty file")
        missing = [c for c in SIM_COLUMNS if c not in header]
        if missing:
            raise DataError(f"{path}: missing column(s) {', '.join(missing)} "
                            f"(expected skid-sim --log-csv output)")
        cols = {h: [] for h in header}
        for lineno, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise DataError(f"{path}:{lineno}: {len(row)} fields, header has {len(header)}")
            for h, v in zip(header, row):
                cols[h].append(v.strip())
    if not cols["time_s"]:
        raise DataError(f"{path}: no data rows")
    out = {}
    for h, v in cols.items():
        if h == "mode":
            out[h] = np.asarray(v)
            continue
        try:
            out[h] = np.asarray(v, dtype=float)
        except ValueError:
            if h in SIM_COLUMNS:
                raise DataError(f"{path}: column {h}: not a number") from None
    return out


def wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def tracking_errors(d):
    """Errors of the true pose in the reference's frame: along-track (ahead +), cross-track
    (left +), heading (wrapped), and the position error's norm."""
    dx, dy = d["true_x"] - d["ref_x"], d["true_y"] - d["ref_y"]
    c, s = np.cos(d["ref_alpha"]), np.sin(d["ref_alpha"])
    return {"along": c * dx + s * dy, "cross": -s * dx + c * dy,
            "heading": wrap(d["true_alpha"] - d["ref_alpha"]), "pos": np.hypot(dx, dy)}


def tracking_stats(d):
    e = tracking_errors(d)
    return {"pos_rms": rms(e["pos"]), "pos_max": float(e["pos"].max()),
            "cross_rms": rms(e["cross"]), "along_rms": rms(e["along"]),
            "heading_rms": rms(e["heading"]), "rows": int(e["pos"].size),
            "duration_s": float(d["time_s"][-1] - d["time_s"][0])}


def mode_bands(d, daemon):
    """[(t_start, t_end, state)] on the CSV's time axis for every stretch that is not RUN.

    The daemon's mode_changes (time since its start, docs/daemon.md "Summary") are shifted so
    that its first change to RUN falls on the CSV's first RUN row: both processes mark the same
    moment, the first RUN command. Without a daemon summary the CSV's mode column (the wire
    mode) gives the bands."""
    t = d["time_s"]
    t0, t1 = float(t[0]), float(t[-1])
    bands = []
    changes = daemon.get("mode_changes") if daemon else None
    if isinstance(changes, list) and changes:
        runs = np.nonzero(d["mode"] == "RUN")[0]
        first_run = next((c for c in changes if isinstance(c, dict) and c.get("to") == "RUN"), None)
        if first_run is not None and runs.size:
            offset = float(t[runs[0]]) - float(first_run.get("time_s") or 0.0)
        else:
            offset = t0
        state, since = (changes[0].get("from") if isinstance(changes[0], dict) else None), t0
        for c in changes:
            if not isinstance(c, dict):
                continue
            ts = float(c.get("time_s") or 0.0) + offset
            if state and state != "RUN" and ts > since:
                bands.append((max(since, t0), min(ts, t1), state))
            state, since = c.get("to"), ts
        if state and state != "RUN" and since < t1:
            bands.append((max(since, t0), t1, state))
        return [b for b in bands if b[1] > b[0]], "daemon summary"
    m = d["mode"]
    i = 0
    while i < m.size:
        j = i
        while j + 1 < m.size and m[j + 1] == m[i]:
            j += 1
        if m[i] != "RUN":
            bands.append((float(t[i]), float(t[min(j + 1, m.size - 1)]), str(m[i])))
        i = j + 1
    return [b for b in bands if b[1] > b[0]], "sim.csv mode column"


BAND_COLOURS = {"DECEL": "orange", "STOP": "red", "WAIT_DATA": "grey", "HOLD": "grey",
                "FINISHED": "green"}


def shade(ax, bands, label=True):
    seen = set()
    for a, b, state in bands:
        ax.axvspan(a, b, color=BAND_COLOURS.get(state, "purple"), alpha=0.15, lw=0,
                   label=state if label and state not in seen else None)
        seen.add(state)


def git_revision():
    """`git describe --always --dirty` of the checkout this script is in, else "unknown"."""
    import subprocess
    try:
        r = subprocess.run(["git", "-C", os.path.dirname(os.path.abspath(__file__)), "describe",
                            "--always", "--dirty"], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return r.stdout.strip() if r.returncode == 0 and r.stdout.strip() else "unknown"


def find_key(node, key):
    if isinstance(node, dict):
        if key in node:
            return node[key]
        for v in node.values():
            found = find_key(v, key)
            if found is not None:
                return found
    return None


def read_config(paths):
    """(u_min, u_max, seed) from the YAML files in order (later ones override, like the tools)."""
    u_min = u_max = seed = None
    if paths:
        import yaml  # python3-yaml, a dependency of the package (debian/control)
    for p in paths:
        with open_input(p) as f:
            try:
                y = yaml.safe_load(f) or {}
            except yaml.YAMLError as e:
                raise DataError(f"{p}: not valid YAML: {e}") from None
        if not isinstance(y, dict):
            raise DataError(f"{p}: expected a YAML mapping")
        ocp = y.get("ocp") if isinstance(y.get("ocp"), dict) else {}
        try:
            if "u_min" in ocp:
                u_min = [float(v) for v in ocp["u_min"]]
            if "u_max" in ocp:
                u_max = [float(v) for v in ocp["u_max"]]
        except (TypeError, ValueError):
            raise DataError(f"{p}: ocp.u_min / ocp.u_max: expected [right, left] numbers") from None
        s = find_key(y, "seed")
        if s is not None:
            seed = s
    return u_min, u_max, seed


def default_configs():
    """config/skid-nmpcd.yaml (the bounds) and config/skid-sim.yaml (the seed) of this tree."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return [p for p in (os.path.join(root, "config", "skid-nmpcd.yaml"),
                        os.path.join(root, "config", "skid-sim.yaml")) if os.path.isfile(p)]


def title_block(meta):
    return (f"trajectory {meta.get('trajectory', 'unknown')} | backend {meta.get('backend', 'unknown')}"
            f" | seed {meta.get('seed', 'unknown')} | config {meta.get('config', 'unknown')}"
            f" | git {meta.get('git', 'unknown')}")


def save_strips(fig, axes, t, title, meta, out_dir, name):
    """Strips over simulator time sharing their x axis: labelled, titled, saved."""
    axes[-1].set_xlabel("simulator time [s]")
    axes[-1].set_xlim(t[0], t[-1])
    axes[0].set_title(title, fontsize=9)
    fig.suptitle(title_block(meta), fontsize=8)
    fig.tight_layout()
    return save(fig, out_dir, name)


def save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_track(d, meta, out_dir):
    """Path coloured by position error, with an inset zoomed at the largest error."""
    from matplotlib.collections import LineCollection
    e = tracking_errors(d)
    err_cm = 100.0 * e["pos"]
    fig, ax = plt.subplots(figsize=(8, 7))
    ax.plot(d["ref_x"], d["ref_y"], "k--", lw=0.8, label="reference")
    pts = np.column_stack([d["true_x"], d["true_y"]]).reshape(-1, 1, 2)
    segs = np.concatenate([pts[:-1], pts[1:]], axis=1) if len(pts) > 1 else np.zeros((0, 2, 2))
    vmax = max(float(err_cm.max()), 1e-6)
    lc = LineCollection(segs, cmap="viridis", norm=plt.Normalize(0.0, vmax), lw=2.2)
    lc.set_array(err_cm[:-1] if len(err_cm) > 1 else err_cm)
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, label="position error [cm]", shrink=0.8)
    k = int(np.argmax(err_cm))
    ax.plot(d["true_x"][k], d["true_y"][k], "rx", ms=9, label=f"largest error {err_cm[k]:.2f} cm")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    # The inset spans a few times the largest error around it, so the gap to the reference shows.
    half = max(5.0 * float(e["pos"][k]), 0.05)
    ins = ax.inset_axes([0.62, 0.62, 0.36, 0.36])
    ins.plot(d["ref_x"], d["ref_y"], "k--", lw=0.8)
    ins.add_collection(LineCollection(segs, cmap="viridis", norm=plt.Normalize(0.0, vmax), lw=2.2,
                                      array=lc.get_array()))
    ins.plot(d["ref_x"][k], d["ref_y"][k], "ko", ms=4)
    ins.plot(d["true_x"][k], d["true_y"][k], "rx", ms=7)
    ins.set_xlim(d["true_x"][k] - half, d["true_x"][k] + half)
    ins.set_ylim(d["true_y"][k] - half, d["true_y"][k] + half)
    ins.set_aspect("equal")
    ins.tick_params(labelsize=6)
    ins.set_title(f"zoom at t = {d['time_s'][k]:.1f} s", fontsize=7)
    ax.indicate_inset_zoom(ins, edgecolor="r")
    ax.set_title(f"Path, coloured by position error (RMS {rms(err_cm):.2f} cm, "
                 f"max {err_cm.max():.2f} cm)", fontsize=10)
    fig.suptitle(title_block(meta), fontsize=8)
    fig.tight_layout()
    return save(fig, out_dir, "track_path.png")


def plot_track_errors(d, bands, band_src, meta, out_dir):
    e = tracking_errors(d)
    t = d["time_s"]
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    for ax, (key, scale, unit, what) in zip(axes, [
            ("heading", 180.0 / math.pi, "deg", "heading error"),
            ("along", 100.0, "cm", "along-track error (ahead +)"),
            ("cross", 100.0, "cm", "cross-track error (left +)")]):
        v = scale * e[key]
        shade(ax, bands, label=ax is axes[0])
        ax.plot(t, v, "C0-", lw=1.0, label=f"RMS {rms(v):.2f} {unit}, max |.| {np.abs(v).max():.2f}")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_ylabel(f"{what} [{unit}]", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    return save_strips(fig, axes, t, f"Tracking errors in the reference's frame (bands: modes other "
                       f"than RUN, from the {band_src})", meta, out_dir, "track_errors.png")


def plot_wheels(d, bands, band_src, u_min, u_max, meta, out_dir):
    t = d["time_s"]
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for i, (ax, side) in enumerate(zip(axes, ("right", "left"))):
        shade(ax, bands, label=i == 0)
        ax.plot(t, d[f"cmd_{side}"], "C0-", lw=1.0, label="command")
        ax.plot(t, d[f"wheel_{side}"], "C1-", lw=0.8, alpha=0.8, label="measured speed")
        if u_min is not None:
            ax.axhline(u_min[i], color="r", ls=":", lw=1.0, label=f"u_min {u_min[i]:g}")
        if u_max is not None:
            ax.axhline(u_max[i], color="r", ls="--", lw=1.0, label=f"u_max {u_max[i]:g}")
        ax.set_ylabel(f"{side} wheel [rad/s]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7, ncol=3)
    return save_strips(fig, axes, t, f"Wheel commands and measured speeds against ocp.u_min/u_max "
                       f"(bands from the {band_src})", meta, out_dir, "wheels.png")


# ---- --report RUN_DIR: the figures of a run directory and a page with the key numbers

def fmt(v, digits=2, scale=1.0):
    if v is None:
        return "n/a"
    v = float(v) * scale
    return f"{v:.{digits}f}" if math.isfinite(v) else "n/a"


def report(run_dir, out_dir, configs):
    """Writes out_dir/index.html and the PNGs it shows; returns the written paths.

    A missing input skips its figures with a note on the page; a malformed one raises DataError
    (naming the file) before anything is written."""
    import html
    if not os.path.isdir(run_dir):
        print(f"plot_results: --report {run_dir}: not a directory", file=sys.stderr)
        sys.exit(EX_NOINPUT)

    def present(name):
        p = os.path.join(run_dir, name)
        return p if os.path.isfile(p) else None

    # Everything is read first: a malformed file stops the report before a half-written page.
    daemon_path, result_path = present("daemon.json"), present("result.json")
    sim_path, cdf_csv_path = present("sim.csv"), present("cycle_time_cdf.csv")
    daemon_obj = read_json(daemon_path) if daemon_path else None
    result = read_json(result_path) if result_path else None
    daemon = daemon_src = None
    if daemon_obj is not None:
        daemon = daemon_part(daemon_obj)
        if daemon is None:
            raise DataError(f"{daemon_path}: not a skid-nmpcd summary (no cycle_time_us, mode_changes)")
        daemon_src = daemon_path
    elif result is not None and daemon_part(result) is not None:
        daemon, daemon_src = daemon_part(result), result_path
    if result is not None and "trajectories" in result and not isinstance(result["trajectories"], list):
        raise DataError(f"{result_path}: trajectories: expected a list")
    # A daemon stopped before its first cycle has a valid summary with nothing to draw.
    no_cycles = daemon is not None and daemon.get("cycles") == 0
    series = cycle_series_from_json(daemon_src, daemon, "skid-nmpcd") \
        if daemon and not no_cycles else None
    cdf_csv = read_cdf(cdf_csv_path) if cdf_csv_path and not series else None
    sim = read_sim_csv(sim_path) if sim_path else None
    u_min, u_max, seed = read_config(configs)
    if daemon is not None:
        for i, m in enumerate(daemon.get("mode_changes") or []):
            if not isinstance(m, dict) or "time_s" not in m or "to" not in m:
                raise DataError(f"{daemon_src}: mode_changes[{i}]: expected {{time_s, from, to, reason}}")
            number(daemon_src, f"mode_changes[{i}].time_s", m["time_s"])

    os.makedirs(out_dir, exist_ok=True)
    traj0 = (result or {}).get("trajectories") or [{}]
    traj0 = traj0[0] if isinstance(traj0[0], dict) else {}
    meta = {"trajectory": (daemon or {}).get("trajectory") or traj0.get("name") or "unknown",
            "backend": " ".join(str(v) for v in ((daemon or {}).get("solver_backend"),
                                                   (daemon or {}).get("solver_threading")) if v)
            or "unknown",
            "seed": seed if seed is not None else "unknown",
            "config": ", ".join(os.path.relpath(p) for p in configs) or "built-in defaults",
            "git": git_revision()}

    figures, notes, written = [], [], []

    def add(path, caption):
        written.append(path)
        figures.append((os.path.basename(path), caption))

    if series:
        add(plot_tail(series, out_dir), f"cycle-time tail, from {os.path.basename(daemon_src)}")
        s = series[0]
        if s["share_faster"] is not None:
            add(plot_cdf([(s["label"], (s["t_us"], s["share_faster"]))], out_dir, True),
                "share of cycles faster than t")
    elif cdf_csv:
        tail = [{"label": key or "cycle time", "t_us": t, "share_faster": sh, "slower_points": None,
                 "overruns": None, "cycles": None} for key, t, sh in cdf_csv]
        add(plot_tail(tail, out_dir), "cycle-time tail, from cycle_time_cdf.csv")
        add(plot_cdf([(c["label"], (c["t_us"], c["share_faster"])) for c in tail], out_dir, True),
            "share of cycles faster than t")
    elif no_cycles:
        notes.append(f"cycle-time figures skipped: {os.path.basename(daemon_src)} records no cycles")
    else:
        notes.append("cycle-time figures skipped: no daemon.json, result.json with a daemon "
                     "summary, or cycle_time_cdf.csv in the run directory")
    stats = None
    if sim is not None:
        bands, band_src = mode_bands(sim, daemon)
        stats = tracking_stats(sim)
        add(plot_track(sim, meta, out_dir), "path coloured by position error, zoomed at the largest")
        add(plot_track_errors(sim, bands, band_src, meta, out_dir),
            "heading, along-track and cross-track error")
        add(plot_wheels(sim, bands, band_src, u_min, u_max, meta, out_dir),
            "wheel commands and measured speeds against ocp.u_min/u_max")
        if u_min is None or u_max is None:
            notes.append("ocp.u_min/u_max not found in the configuration: no bound lines")
    else:
        notes.append("tracking figures (path, errors, wheels) skipped: no sim.csv in the run directory")

    rows = []
    if stats:
        rows += [("position error RMS [cm] (sim.csv, true against reference)", "pos_rms_cm",
                  fmt(stats["pos_rms"], 3, 100.0)),
                 ("position error max [cm] (sim.csv)", "pos_max_cm", fmt(stats["pos_max"], 3, 100.0)),
                 ("cross-track error RMS [cm] (sim.csv)", "cross_rms_cm", fmt(stats["cross_rms"], 3, 100.0)),
                 ("along-track error RMS [cm] (sim.csv)", "along_rms_cm", fmt(stats["along_rms"], 3, 100.0)),
                 ("heading error RMS [deg] (sim.csv)", "heading_rms_deg",
                  fmt(stats["heading_rms"], 3, 180.0 / math.pi)),
                 ("logged time [s] (sim.csv)", "logged_s", fmt(stats["duration_s"], 1))]
    pe = traj0.get("position_error_m") if isinstance(traj0.get("position_error_m"), dict) else None
    if pe:
        rows += [("position error RMS / max [cm] (result.json, the simulator's score)", "result_pos_cm",
                  f"{fmt(pe.get('rms'), 3, 100.0)} / {fmt(pe.get('max'), 3, 100.0)}")]
    if daemon:
        ct = daemon.get("cycle_time_us") if isinstance(daemon.get("cycle_time_us"), dict) else {}
        rows += [("cycles", "cycles", html.escape(str(daemon.get("cycles", "n/a")))),
                 ("cycle time median / p99 / p99.9 / max [us]", "cycle_us",
                  " / ".join(fmt(ct.get(k), 0) for k in ("median", "p99", "p999", "max"))),
                 ("cycle time p99 [us]", "cycle_p99_us", fmt(ct.get("p99"), 0)),
                 ("cycle time max [us]", "cycle_max_us", fmt(ct.get("max"), 0)),
                 ("overruns (deadline misses)", "overruns", html.escape(str(daemon.get("overruns", "n/a")))),
                 ("skipped deadlines", "skipped_deadlines", html.escape(str(daemon.get("skipped_deadlines", "n/a"))))]
        changes = daemon.get("mode_changes") or []
        rows.append(("mode changes", "mode_changes", f"{len(changes)}: " + "; ".join(
            f"{html.escape(str(m.get('from')))}&rarr;{html.escape(str(m.get('to')))} "
            f"at {fmt(m.get('time_s'))} s "
            f"({html.escape(str(m.get('reason')))})" for m in changes) if changes else "0"))
        missions = daemon.get("missions") or []
        rows.append(("mission results", "missions", "; ".join(
            html.escape(f"{m.get('mission_id') or '(autostart)'}: {m.get('outcome')}"
                        + (f" by {m['by']}" if m.get("by") else "")
                        + (f" ({m['detail']})" if m.get("detail") else ""))
            for m in missions if isinstance(m, dict)) or "none recorded"))
    elif cdf_csv:
        notes.append("no daemon summary: overruns, mode changes and missions unknown")

    page = ["<!DOCTYPE html>", "<html><head><meta charset=\"utf-8\">",
            f"<title>skid-nmpc run report: {html.escape(os.path.basename(os.path.abspath(run_dir)))}</title>",
            "<style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}"
            "td,th{border:1px solid #999;padding:3px 8px;text-align:left}"
            "img{max-width:100%;border:1px solid #ccc}.note{color:#a40}</style></head><body>",
            f"<h1>Run report: {html.escape(os.path.abspath(run_dir))}</h1>",
            f"<p>{html.escape(title_block(meta))}</p>", "<h2>Summary</h2>", "<table>"]
    page += [f"<tr><th>{html.escape(k)}</th><td id=\"{i}\">{v}</td></tr>" for k, i, v in rows]
    page.append("</table>")
    if notes:
        page.append("<h2>Notes</h2><ul>")
        page += [f"<li class=\"note\">{html.escape(n)}</li>" for n in notes]
        page.append("</ul>")
    page.append("<h2>Figures</h2>")
    for name, caption in figures:
        page.append(f"<figure><img src=\"{html.escape(name)}\" alt=\"{html.escape(name)}\">"
                    f"<figcaption>{html.escape(name)}: {html.escape(caption)}</figcaption></figure>")
    page.append("</body></html>")
    index = os.path.join(out_dir, "index.html")
    with open(index, "w") as f:
        f.write("\n".join(page) + "\n")
    written.append(index)
    return written


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.split("\n")[1:]))
    ap.add_argument("--log-csv", action="append", default=[], metavar="PATH",
                    help="closed-loop log (skid-eval/skid-sim --log-csv); repeatable")
    ap.add_argument("--cdf", action="append", default=[], metavar="PATH[=LABEL]",
                    help="cycle-time CDF (t_us,share_faster); repeatable, overlaid")
    ap.add_argument("--hist", action="append", default=[], metavar="PATH[=LABEL]",
                    help="latency histogram from t_us,share_faster; repeatable, overlaid")
    ap.add_argument("--cycle-cdf", action="store_true",
                    help="also draw each --log-csv trajectory's cycle_us on the CDF plot")
    ap.add_argument("--residuals", action="append", default=[], metavar="PATH",
                    help="skid-identify --residuals-csv; repeatable")
    ap.add_argument("--report", metavar="RUN_DIR",
                    help="a run directory (tools/run-e2e --out-dir, tools/soak): PNGs and index.html")
    ap.add_argument("--config", action="append", default=[], metavar="FILE",
                    help="YAML for ocp.u_min/u_max and the seed (--report; repeatable, in order; "
                         "default config/skid-nmpcd.yaml and config/skid-sim.yaml)")
    ap.add_argument("--out", metavar="DIR",
                    help="folder for the PNGs (--report: default RUN_DIR/report)")
    ap.add_argument("--linear-x", action="store_true",
                    help="linear time axis on the CDF plot (default: logarithmic)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return EX_USAGE if e.code else 0
    if not args.log_csv and not args.cdf and not args.hist and not args.residuals and not args.report:
        print("plot_results: give --report, --log-csv, --cdf, --hist and/or --residuals",
              file=sys.stderr)
        return EX_USAGE
    if args.report and (args.log_csv or args.cdf or args.hist or args.residuals):
        print("plot_results: --report takes no other inputs", file=sys.stderr)
        return EX_USAGE
    if not args.out and not args.report:
        print("plot_results: --out DIR is required", file=sys.stderr)
        return EX_USAGE

    written = []
    curves = []
    points = []
    tail = []
    try:
        if args.report:
            configs = args.config or default_configs()
            for w in report(args.report, args.out or os.path.join(args.report, "report"), configs):
                print(w)
            return 0
        os.makedirs(args.out, exist_ok=True)
        for res in args.residuals:
            written.append(plot_residuals(res, args.out))
        for log in args.log_csv:
            for name, d in read_log(log).items():
                written.append(plot_path(name, d, args.out))
                written.append(plot_error(name, d, args.out))
                if args.cycle_cdf:
                    if "cycle_us" not in d:
                        raise DataError(f"{log}: --cycle-cdf needs a cycle_us column")
                    label = name if len(args.log_csv) == 1 else \
                        f"{name} ({os.path.splitext(os.path.basename(log))[0]})"
                    curves.append((label, empirical_cdf(d["cycle_us"])))
        if args.cdf or curves:
            for spec in args.cdf:
                path, _, label = spec.partition("=")
                label = label or os.path.splitext(os.path.basename(path))[0]
                if is_json_file(path):
                    # A summary (skid-nmpcd, skid-eval, run-e2e --json): its CDF, or its percentiles.
                    for s in cycle_series_from_json(path, read_json(path), label):
                        tail.append(s)
                        if s["share_faster"] is not None:
                            curves.append((s["label"], (s["t_us"], s["share_faster"])))
                        else:
                            points.append((s["label"], (s["t_us"], 1.0 - s["slower_points"])))
                    continue
                for key, t_us, share in read_cdf(path):
                    # skid-bench files hold one series per backend: "LABEL: backend".
                    name = f"{label}: {key}" if key and len(args.cdf) > 1 else (key or label)
                    curves.append((name, (t_us, share)))
                    tail.append({"label": name, "t_us": t_us, "share_faster": share,
                                 "slower_points": None, "overruns": None, "cycles": None})
            written.append(plot_cdf(curves, args.out, not args.linear_x, points))
            if tail:
                written.append(plot_tail(tail, args.out))
        if args.hist:
            hists = []
            for spec in args.hist:
                path, _, label = spec.partition("=")
                label = label or os.path.splitext(os.path.basename(path))[0]
                for key, t_us, share in read_cdf(path):
                    hists.append((f"{label}: {key}" if key else label, (t_us, share)))
            written.append(plot_hist(hists, args.out))
    except DataError as e:
        print(f"plot_results: {e}", file=sys.stderr)
        return EX_DATAERR
    for w in written:
        print(w)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
