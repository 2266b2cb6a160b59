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

All kinds can be given in one call. Exit codes: 0 ok, 64 bad usage, 65 bad data, 66 missing file.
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

# Columns of the closed-loop log used here (src/sim.cpp closed_loop_csv_header()).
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


def plot_cdf(curves, out_dir, log_x):
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, (t_us, share) in curves:
        # A step curve from (first edge, 0): share is "faster than t" at each bin's upper edge.
        ax.step(np.concatenate(([t_us[0]], t_us)), 100.0 * np.concatenate(([0.0], share)),
                where="post", lw=1.5, label=label)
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
    ap.add_argument("--out", required=True, metavar="DIR", help="folder for the PNGs")
    ap.add_argument("--linear-x", action="store_true",
                    help="linear time axis on the CDF plot (default: logarithmic)")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:
        return EX_USAGE if e.code else 0
    if not args.log_csv and not args.cdf and not args.hist and not args.residuals:
        print("plot_results: give --log-csv, --cdf, --hist and/or --residuals", file=sys.stderr)
        return EX_USAGE
    os.makedirs(args.out, exist_ok=True)

    written = []
    curves = []
    try:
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
                for key, t_us, share in read_cdf(path):
                    # skid-bench files hold one series per backend: "LABEL: backend".
                    name = f"{label}: {key}" if key and len(args.cdf) > 1 else (key or label)
                    curves.append((name, (t_us, share)))
            written.append(plot_cdf(curves, args.out, not args.linear_x))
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
