#!/usr/bin/python3
"""End-to-end tests: skid-nmpcd and skid-sim as real processes on 127.0.0.1 (free ports).

    e2e.py SCENARIO --source-dir DIR --build-dir DIR

Scenarios (each bounded, well under a minute): tracking, restart, inject, sigterm, stall,
pose_outage, config, send_fault, freeze, tracking_async, daemon_restart, sim_freeze, impostor, auth,
start_turn_in_place, start_gate_heading, under_load, stop_at_end.
Every process started here is stopped on every exit path (by its pid). Exit 0 = pass,
77 = skipped (a tool the scenario needs is missing).
"""
import argparse
import csv
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

# The reference codec of docs/protocol.md (tools/codec/skid_wire.py, checked against the C++ one).
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "codec"))
import skid_wire  # noqa: E402

MAGIC, VERSION = skid_wire.MAGIC, skid_wire.VERSION
# slam_error: position RMS bounds at 1x and 3x over the 60 s circle from rest, 1.3 times the
# measured 0.97 and 2.66 cm (the white-noise filter: 1.16 and 4.38 cm; docs/estimation.md).
SLAM_E2E_RMS_BOUND_M = (0.0126, 0.035)
POSE, WHEELS, COMMAND = 1, 2, 3


def free_ports(n):
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def packet(mtype, seq, payload, sender_ns=None, magic=MAGIC, version=VERSION, crc_ok=True):
    """A wire message as docs/protocol.md describes it."""
    if sender_ns is None:
        sender_ns = time.monotonic_ns()
    return skid_wire.message(mtype, seq, sender_ns, payload, magic, version, crc_ok)


pose_payload = skid_wire.pose_payload
wheel_payload = skid_wire.wheel_payload


class Fail(Exception):
    pass


def check(cond, msg):
    if not cond:
        raise Fail(msg)
    print("  ok:", msg)


class Run:
    """One daemon + simulator setup with its own ports, config and logs."""

    def __init__(self, args, name, extra_yaml=""):
        self.args = args
        self.dir = tempfile.mkdtemp(prefix=f"skid-e2e-{name}-")
        self.pose_port, self.wheel_port, self.cmd_port = free_ports(3)
        # Timeouts relaxed for a shared 2-core machine (other builds stall processes for tens of
        # ms); the behaviour under test is the same.
        self.override = os.path.join(self.dir, "test.yaml")
        with open(self.override, "w") as f:
            f.write(f"daemon: {{pose_port: {self.pose_port}, wheel_port: {self.wheel_port}, "
                    f"command_port: {self.cmd_port}, wheel_timeout_s: 0.1, pose_timeout_s: 0.5, "
                    f"recovery_hold_s: 0.3, status: {{log_level: info}}}}\n")
            f.write(f"simulator: {{command_port: {self.cmd_port}, pose_port: {self.pose_port}, "
                    f"wheel_port: {self.wheel_port}, command_timeout_s: 0.15, "
                    f"realtime: {{fifo_priority: 40}}}}\n")
            # The start-up mission starts by itself (the shipped service waits for Start).
            f.write("mission: {autostart: true}\n")
            f.write("operator: {listen: '127.0.0.1:0'}\n")  # any free port
            f.write(extra_yaml)
        self.procs = []
        self.daemon = None
        self.sims = []

    def daemon_cmd(self):
        return [os.path.join(self.args.build_dir, "bin/skid-nmpcd"),
                "--config", os.path.join(self.args.source_dir, "config/skid-nmpcd.yaml"),
                "--config", self.override]

    def sim_cmd(self):
        return [os.path.join(self.args.build_dir, "bin/skid-sim"),
                "--config", os.path.join(self.args.source_dir, "config/skid-sim.yaml"),
                "--config", self.override]

    def start(self, cmd, log_name, env=None):
        log = open(os.path.join(self.dir, log_name), "w")
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
        p.log_path = log.name
        self.procs.append(p)
        return p

    def start_daemon(self, env=None, log_name="daemon.log"):
        self.daemon_json = os.path.join(self.dir, "daemon.json")
        self.daemon = self.start(self.daemon_cmd() + ["--summary-json", self.daemon_json], log_name, env)
        return self.daemon

    def add_daemon_config(self, name, text):
        """A config file applied after test.yaml (a second "daemon:" there would be a duplicate
        key), named on every later daemon command line; its path, for rewriting it."""
        path = os.path.join(self.dir, name)
        with open(path, "w") as f:
            f.write(text)
        base_cmd = self.daemon_cmd
        self.daemon_cmd = lambda: base_cmd() + ["--config", path]
        return path

    def start_sim(self, extra=()):
        """A simulator; its summary in .json, the commands it received in .commands (its own
        --commands-csv unless extra names one)."""
        i = len(self.sims)
        js = os.path.join(self.dir, f"sim{i}.json")
        extra = list(extra)
        if "--commands-csv" in extra:
            cmds = extra[extra.index("--commands-csv") + 1]
        else:
            cmds = os.path.join(self.dir, f"commands{i}.csv")
            extra += ["--commands-csv", cmds]
        p = self.start(self.sim_cmd() + ["--summary-json", js] + extra, f"sim{i}.log")
        p.json, p.commands = js, cmds
        self.sims.append(p)
        return p

    def log(self, p):
        with open(p.log_path) as f:
            return f.read()

    def wait_log(self, p, text, timeout_s, count=1):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.log(p).count(text) >= count:
                return True
            if p.poll() is not None:
                break
            time.sleep(0.02)
        return self.log(p).count(text) >= count

    def stop(self, p, sig=signal.SIGTERM, timeout_s=10.0):
        if p.poll() is None:
            p.send_signal(sig)
        try:
            return p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
            raise Fail(f"{p.args[0]} did not exit within {timeout_s} s of signal {sig}")

    def cleanup(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
                p.wait()

    def dump(self):
        for p in self.procs:
            print(f"--- {p.log_path}")
            print(self.log(p)[-3000:])


class Notify:
    """A stand-in for systemd's notify socket: collects the sd_notify messages of one process."""

    def __init__(self, run, watchdog_usec=400000):
        self.path = os.path.join(run.dir, "notify.sock")
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(self.path)
        self.sock.settimeout(0.2)
        self.msgs, self._stop = [], threading.Event()
        self.env = dict(os.environ, NOTIFY_SOCKET=self.path, WATCHDOG_USEC=str(watchdog_usec))
        self._th = threading.Thread(target=self._read, daemon=True)
        self._th.start()

    def _read(self):  # systemd reads at once; a full queue would block the sender
        while not self._stop.is_set():
            try:
                self.msgs.append((time.monotonic(), self.sock.recv(4096).decode()))
            except socket.timeout:
                pass
            except OSError:
                break

    def texts(self):
        return [m for _, m in self.msgs]

    def close(self):
        self._stop.set()
        self._th.join()
        self.sock.close()


def load(path):
    """A summary; a daemon's is also held to the off-path guard's hazard: no scenario here drives
    off its path, so a trip is a false one (docs/safety.md, "Off-path guard")."""
    with open(path) as f:
        d = json.load(f)
    if isinstance(d, dict) and "path_guard" in d:
        g = d["path_guard"]
        check(g["trips"] == 0, f"no off_path trip (largest path error {g['error_max_m'] * 100:.1f} cm, "
                               f"heading {g['heading_error_max_rad']:.3f} rad)")
    return d


def shipped_value(args, dotted):
    """A value of config/skid-nmpcd.yaml (the daemon's settings the scenarios do not override)."""
    import yaml  # Debian python3-yaml
    with open(os.path.join(args.source_dir, "config/skid-nmpcd.yaml")) as f:
        node = yaml.safe_load(f)
    for key in dotted.split("."):
        node = node[key]
    return node


def sim_rows(path):
    """The simulator's --log-csv rows (floats, mode as text): the command it last received
    (cmd_right, cmd_left; the wire command while mode is run and braking 0) at plant time."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k != "mode":
                r[k] = float(v)
    return rows


def reference_rests(rows, rest_mps):
    """Reference times (ref_time_s) at which the reference, as the simulator samples it at the
    commands' trajectory time (ref_x, ref_y), is at rest (slower than rest_mps over 0.1 s) after
    it has moved: its pauses and its end, not the start."""
    pts, last = [], None
    for r in rows:
        if last is None or r["ref_time_s"] > last + 1e-9:
            pts.append((r["ref_time_s"], r["ref_x"], r["ref_y"]))
            last = r["ref_time_s"]
    rests, moved, j = [], False, 0
    for i, (t, x, y) in enumerate(pts):
        j = max(j, i)
        while j < len(pts) and pts[j][0] < t + 0.1:
            j += 1
        if j == len(pts):
            a, b = (pts[i - 1], pts[i]) if i > 0 else (pts[i], pts[i])
        else:
            a, b = pts[i], pts[j]
        dt = b[0] - a[0]
        v = math.hypot(b[1] - a[1], b[2] - a[2]) / dt if dt > 0 else 0.0
        if v >= rest_mps:
            moved = True
        elif moved:
            rests.append(t)
    return rests


def check_run_commands(args, rows, cmds, summaries, bidirectional=False):
    """Wire commands in RUN within [u_min, u_max] ([-u_max, u_max] bidirectional) in the
    simulator's log (rows), and their rate of change within du on the stream it received (cmds:
    read_commands, with the daemon's summaries, one per daemon process; check_command_rates).
    Forward only, below u_min (never below 0) only for a stop at rest: within 1.25 s of the
    reference at rest after it has moved (the wheel floor, docs/velocity.md: released 0.5 s before
    the reference falls below u_min, under 0.5 s before the rest on the retimed ends of these
    references; back to u_min within 1 s after; + one stage and the log's delay)."""
    u_min, u_max = shipped_value(args, "ocp.u_min"), shipped_value(args, "ocp.u_max")
    if bidirectional:
        u_min = [-u for u in u_max]
    run = [r for r in rows if r["mode"] == "run" and r["braking"] == 0]
    check(len(run) > 100, f"{len(run)} logged RUN commands")
    # The rest speed: the reference's mean wheel speed below half u_min (reference_moving).
    rests = [] if bidirectional else reference_rests(
        rows, 0.5 * min(u_min) * shipped_value(args, "platform.wheel_radius_m"))
    rest_pts = rests[::10] + rests[-1:]  # every 10th of the ~1 ms rows is dense enough for 1.25 s
    near_rest = lambda t: any(abs(t - tau) <= 1.25 for tau in rest_pts)
    sides = ("cmd_right", "cmd_left")
    out = [r for r in run if not all(u_min[i] - 1e-9 <= r[c] <= u_max[i] + 1e-9 for i, c in enumerate(sides))
           and not (all(-1e-9 <= r[c] <= u_max[i] + 1e-9 for i, c in enumerate(sides)) and near_rest(r["ref_time_s"]))]
    released = sum(1 for r in run if min(r[c] for c in sides) < min(u_min) - 1e-9)
    check(not out, f"every RUN command within [u_min, u_max] = [{u_min}, {u_max}], below u_min only at "
                   f"a stop at rest ({released} there; {len(out)} outside{', first at t=%.3f s' % out[0]['time_s'] if out else ''})")
    check_command_rates(args, cmds, summaries,
                        daemon_states(cmds, summaries[0]) if len(summaries) == 1 else None)


# --- scenarios ------------------------------------------------------------------------------

def documented_summary_keys(source_dir):
    """The top-level keys of docs/daemon.md's "Summary" table, in its order (its fields are
    compared with to_json(DaemonSummary) by daemon_summary_keys_test)."""
    keys, in_section = [], False
    with open(os.path.join(source_dir, "docs", "daemon.md")) as f:
        for line in f:
            if line.startswith("## "):
                in_section = line.startswith("## Summary (`--summary-json`)")
            elif in_section and line.startswith("| `"):
                keys.append(line.split("`")[1])
    return keys


def scenario_tracking(args, threading="sync"):
    """tools/run-e2e (README command (a)) on the lemniscate: tracking within the stated bound."""
    out = tempfile.mkdtemp(prefix="skid-e2e-tracking-")
    cfg = os.path.join(out, "relaxed.yaml")
    with open(cfg, "w") as f:
        # Timeouts relaxed further than elsewhere: this scenario measures tracking, and a stall of
        # the shared CI machine must not turn into a STOP (the restart scenario tests timeouts).
        # wheel_predict_s too: a 100 ms stall of the simulator on this VM otherwise gives the
        # graded DECEL for late wheel speeds (tested by sim_freeze), not tracking.
        f.write("daemon: {wheel_timeout_s: 0.3, wheel_predict_s: 0.25, pose_timeout_s: 0.5}\n"
                "simulator: {command_timeout_s: 0.35}\n")
        f.write(f"solver: {{threading: {threading}}}\n")
    js = os.path.join(out, "result.json")
    r = subprocess.run([os.path.join(args.source_dir, "tools/run-e2e"), "--build-dir", args.build_dir,
                        "--duration-s", str(args.duration_s), "--config", cfg, "--out-dir", out,
                        "--json", js, "--log-commands"], timeout=args.duration_s + 40)
    check(r.returncode == 0, f"run-e2e exits 0 (got {r.returncode})")
    res = load(js)
    t, d, sm = res["trajectories"][0], res["daemon"], res["simulator"]
    check(t["tracked_s"] >= 0.8 * args.duration_s, f"tracked {t['tracked_s']:.1f} s of {args.duration_s} s")
    rms, mx = t["position_error_m"]["rms"], t["position_error_m"]["max"]
    check(rms <= args.rms_bound_m, f"position RMS against ground truth {rms:.4f} m <= {args.rms_bound_m} m")
    check(mx <= 3 * args.rms_bound_m, f"position max {mx:.4f} m <= {3 * args.rms_bound_m} m")
    check(t["commands_out_of_bounds"] == 0, "no RUN command outside [0, u_max] (simulator's count)")
    with open(os.path.join(out, "sim.csv")) as f:
        header, rows = f.readline().strip().split(","), sum(1 for _ in f)
    check_run_commands(args, sim_rows(os.path.join(out, "sim.csv")),
                       read_commands(os.path.join(out, "commands.csv")), [d])
    check(header[:2] == ["time_s", "ref_time_s"] and "pos_err_m" in header and rows >= 50 * args.duration_s,
          f"--log-csv: {rows} rows of {len(header)} columns")
    reasons = [m["reason"] for m in d["mode_changes"]]
    check(reasons == ["started", "signal"], f"modes: started, then STOP on SIGTERM only ({reasons})")
    check(d["stop_sent"] and sm["last_command_mode"] == "stop", "STOP was the last command the simulator got")
    # The estimator block after the final STOP (which restarts the filter) is the run's: the fixes
    # of 20 Hz VSLAM over the run, the ICR expansion moved from the nominal 1.0 towards the
    # simulated plant's 1.1 (config/skid-sim.yaml), the one restart at the STOP.
    e = d["estimator"]
    check(e["has_pose"] and e["fixes_used"] >= 0.5 * 20 * args.duration_s and e["restarts"] == 1,
          f"daemon summary estimator: {e['fixes_used']} fixes used, {e['fixes_rejected']} gated "
          f"(longest run {e['longest_gated_run']}, {e['longest_gated_run_s']:.2f} s), "
          f"{e['restarts']} restart, odometry {e['odometry_s']:.2f} s")
    check(e["icr_expansion"] > 1.03 and e["pose_std_m"] > 0.0,
          f"daemon summary estimator: ICR expansion {e['icr_expansion']:.4f} (nominal 1, plant 1.1), "
          f"radius scale {e['radius_scale']:.4f}, fix noise {e['fix_noise_m']:.4f} m, "
          f"pose std {e['pose_std_m']:.4f} m")
    # Every deadline is either served or counted as skipped (overruns are never hidden): over the
    # daemon's run, cycles + skipped deadlines = elapsed time x rate, less the start-up solve.
    rate = d["control_rate_hz"]
    elapsed = d["mode_changes"][-1]["time_s"]
    got = d["cycles"] + d["skipped_deadlines"]
    lo = (elapsed - d["init_solve_time_us_max"] * 1e-6 - 0.5) * rate
    check(lo <= got <= (elapsed + 0.1) * rate,
          f"{d['cycles']} cycles + {d['skipped_deadlines']} skipped deadlines = {got} over {elapsed:.1f} s at "
          f"{rate:.0f} Hz ({d['overruns']} overruns)")
    check(d["solver_threading"] == threading, f"solver.threading {d['solver_threading']}")
    # The daemon's own summary has the keys docs/daemon.md's "Summary" lists (`async` in async
    # mode only), in its order.
    documented = [k for k in documented_summary_keys(args.source_dir) if k != "async" or threading == "async"]
    check(list(d) == documented, "the summary's keys are the ones docs/daemon.md lists, in order"
          + ("" if list(d) == documented else f": not documented {sorted(set(d) - set(documented))}, "
             f"not written {sorted(set(documented) - set(d))}"))
    return d


def scenario_slam_error(args):
    """The recorded SLAM error (docs/vslam-error.md) replayed into skid-sim's pose stream at 1x and
    3x on the circle, the daemon's estimator with the fix bias (docs/estimation.md, "Biased
    SLAM"): by the daemon's own summary no run of gated fixes over 1 s and no time on odometry
    alone beyond the 0.25 s pose timeout, and tracking against ground truth within the bound."""
    series = os.path.join(args.source_dir, "config/vslam-errors/fr2_desk_orb.csv")
    duration_s = max(args.duration_s, 60.0)
    for scale, rms_bound_m in ((1.0, SLAM_E2E_RMS_BOUND_M[0]), (3.0, SLAM_E2E_RMS_BOUND_M[1])):
        out = tempfile.mkdtemp(prefix=f"skid-e2e-slam-{scale:g}x-")
        cfg = os.path.join(out, "slam.yaml")
        with open(cfg, "w") as f:
            f.write(f"plant: {{vslam_error_file: {series}, vslam_error_scale: {scale},"
                    " vslam_position_noise_m: 0, vslam_heading_noise_rad: 0}\n"
                    "estimator: {heading_noise_rad: 0.02, fix_bias_position_std_m: 0.01,"
                    " fix_bias_heading_std_rad: 0.03}\n"
                    # Wheel timeouts relaxed as in tracking (a stall of the shared machine is not
                    # this test's subject); the pose timeout is the default: it counts odometry.
                    "daemon: {wheel_timeout_s: 0.3, wheel_predict_s: 0.25}\n"
                    "simulator: {command_timeout_s: 0.35}\n")
        js = os.path.join(out, "result.json")
        r = subprocess.run([os.path.join(args.source_dir, "tools/run-e2e"), "--build-dir", args.build_dir,
                            "--trajectory", "circle", "--duration-s", str(duration_s), "--config", cfg,
                            "--out-dir", out, "--json", js], timeout=duration_s + 40)
        check(r.returncode == 0, f"{scale:g}x: run-e2e exits 0 (got {r.returncode})")
        res = load(js)
        t, e = res["trajectories"][0], res["daemon"]["estimator"]
        rms = t["position_error_m"]["rms"]
        check(e["longest_gated_run_s"] <= 1.0 and e["odometry_s"] <= 0.5,
              f"{scale:g}x: {e['fixes_rejected']} of {e['fixes_used'] + e['fixes_rejected']} fixes gated, "
              f"longest run {e['longest_gated_run_s']:.2f} s <= 1 s, on odometry {e['odometry_s']:.2f} s <= 0.5 s")
        check(rms <= rms_bound_m, f"{scale:g}x: position RMS against ground truth {rms:.4f} m <= {rms_bound_m} m")


def scenario_tracking_async(args):
    """As tracking, with solver.threading: async (rti): the same tracking and wire-rate bounds
    (measured 1.82 cm RMS over 20 s at load 18 on 2 cores, the sync run's 1.85 cm), and the
    commands come from the solver thread's plans, not from the start-up plan."""
    d = scenario_tracking(args, threading="async")
    a = d["async"]
    check(a["failed_solves"] == 0 and a["adopted_starts"] == 1,
          f"{a['solves']} solves, {a['failed_solves']} failed, {a['adopted_starts']} start adopted")
    # Nearly every RUN cycle took a new plan (measured 98 %: a solve every cycle, and a cycle or
    # two where the solver's tick fell behind); the start-up plan only until the first one.
    check(a["plans_taken"] >= 0.5 * d["run_cycles"] and a["start_plan_cycles"] < 100,
          f"{a['plans_taken']} plans taken over {d['run_cycles']} RUN cycles, "
          f"{a['start_plan_cycles']} on the start-up plan")
    check(d["fallbacks"] == a["stale_cycles"],
          f"fallbacks ({d['fallbacks']}) are the stale-plan cycles ({a['stale_cycles']})")


def scenario_restart(args):
    """Kill the simulator mid-run: the daemon reaches STOP within its wheel timeout (+ one
    status cycle) and resumes (re-initialise, RUN) when a new simulator comes back."""
    run = Run(args, "restart")
    try:
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        time.sleep(3.0)
        kill_ns = time.monotonic_ns()
        run.sims[0].kill()
        run.sims[0].wait()
        check(run.wait_log(d, "wheel_speeds_timeout", 5), "daemon reports the wheel-speed timeout")
        time.sleep(1.0)
        run.start_sim()
        check(run.wait_log(d, "(recovered)", 30), "daemon recovers (re-initialise, RUN) with the new simulator")
        time.sleep(2.0)
        check(run.stop(d) == 0, "daemon exits 0 on SIGTERM")
        check(run.stop(run.sims[1]) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        changes = [(m["to"], m["reason"]) for m in s["mode_changes"]]
        print("  mode changes:", changes)
        # Late wheel speeds first decelerate (wheel_predict_s), then STOP at wheel_timeout_s
        # (docs/safety.md); the recovery passes the start gate again.
        check(changes[:4] == [("RUN", "started"), ("DECEL", "wheel_speeds_late"),
                              ("STOP", "wheel_speeds_timeout"), ("RUN", "recovered")],
              "RUN, DECEL (wheel speeds late), STOP (wheel speeds timeout), RUN (recovered)")
        stop_ns = s["start_monotonic_ns"] + s["mode_changes"][2]["time_s"] * 1e9
        delay = (stop_ns - kill_ns) * 1e-9
        # wheel_timeout_s = 0.1 here; detection happens at the next cycle, so the bound adds the
        # longest cycle (Ipopt on a shared machine) and 50 ms of scheduling slack.
        bound = 0.1 + s["cycle_time_us"]["max"] * 1e-6 + 0.05
        check(0.05 < delay <= bound,
              f"STOP {delay * 1000:.0f} ms after the kill (timeout 100 ms, bound {bound * 1000:.0f} ms)")
        check(s["init_solves"] >= 2, f"re-initialised ({s['init_solves']} start-up solves)")
        sim1 = load(run.sims[1].json)["simulator"]
        check(sim1["commands_by_mode"]["run"] > 100, f"new simulator got {sim1['commands_by_mode']['run']} RUN commands")
        check(sim1["last_command_mode"] == "stop", "and STOP at the end")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def inject(run, seconds, rate_hz):
    """Malformed and foreign-sender packets at rate_hz to both input ports. Returns the counts
    sent per (stream, reason)."""
    ok = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ok.bind(("127.0.0.1", 0))  # an allowed sender sending garbage
    foreign = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    foreign.bind(("127.0.0.2", 0))  # not in allowed_senders
    rng = random.Random(7)
    now = time.monotonic_ns
    far_pose = lambda: pose_payload(500.0, -300.0, 2.0, now())  # would wreck tracking if used
    kinds = [
        ("pose", "foreign_sender", foreign, lambda: packet(POSE, 10**9, far_pose())),
        ("wheel_speeds", "foreign_sender", foreign, lambda: packet(WHEELS, 10**9, wheel_payload([5.0] * 4, now()))),
        ("pose", "wrong_size", ok, lambda: bytes(rng.randrange(256) for _ in range(rng.randrange(1, 24)))),  # shorter than header + CRC
        ("pose", "bad_magic", ok, lambda: packet(POSE, 10**9, far_pose(), magic=0x12345678)),
        ("pose", "bad_version", ok, lambda: packet(POSE, 10**9, far_pose(), version=7)),
        # A sender still on protocol version 1: its own reason (docs/protocol.md, "Versioning").
        ("wheel_speeds", "unsupported_version", ok, lambda: packet(WHEELS, 10**9, wheel_payload([5.0] * 4, now()), version=1)),
        ("pose", "bad_type", ok, lambda: packet(WHEELS, 10**9, wheel_payload([5.0] * 4, now()))),
        ("pose", "bad_crc", ok, lambda: packet(POSE, 10**9, far_pose(), crc_ok=False)),
        ("pose", "non_finite", ok, lambda: packet(POSE, 10**9, pose_payload(float("nan"), 0.0, 0.0, now()))),
        ("pose", "out_of_range", ok, lambda: packet(POSE, 10**9, pose_payload(0.0, 0.0, 0.0, now(), quality=3.0))),
        ("pose", "stale", ok, lambda: packet(POSE, 0, far_pose())),
        ("wheel_speeds", "bad_crc", ok, lambda: packet(WHEELS, 10**9, wheel_payload([5.0] * 4, now()), crc_ok=False)),
        ("wheel_speeds", "non_finite", ok, lambda: packet(WHEELS, 10**9, wheel_payload([float("inf"), 0, 0, 0], now()))),
        ("wheel_speeds", "out_of_range", ok, lambda: packet(WHEELS, 10**9, wheel_payload([99.0, 0, 0, 0], now()))),
        ("wheel_speeds", "stale", ok, lambda: packet(WHEELS, 0, wheel_payload([5.0] * 4, now()))),
        ("wheel_speeds", "bad_type", ok, lambda: packet(POSE, 10**9, far_pose())),
    ]
    ports = {"pose": run.pose_port, "wheel_speeds": run.wheel_port}
    sent = {}
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < seconds:
        stream, reason, sock, make = kinds[n % len(kinds)]
        sock.sendto(make(), ("127.0.0.1", ports[stream]))
        sent[(stream, reason)] = sent.get((stream, reason), 0) + 1
        n += 1
        ahead = n / rate_hz - (time.monotonic() - t0)
        if ahead > 0.001:
            time.sleep(ahead)
    return sent, n / (time.monotonic() - t0)


def stop_and_count(run, d, sent):
    """After an injection: stop both processes (exit 0) and check that every injected kind was
    counted under its reason. Returns the daemon's and the simulator's summaries."""
    time.sleep(1.0)
    check(run.stop(d) == 0, "daemon exits 0")
    check(run.stop(run.sims[0]) == 0, "simulator exits 0")
    s, sim = load(run.daemon_json), load(run.sims[0].json)
    for (stream, reason), n in sorted(sent.items()):
        got = s["packets"][stream]["rejected"][reason]
        # The kernel may drop some of a burst (socket buffer); none may be accepted.
        check(0.8 * n <= got <= n, f"{stream}/{reason}: {got} counted of {n} injected")
    return s, sim


def scenario_inject(args):
    """Malformed and foreign-sender packets at a high rate: counted per reason, ignored, and the
    command stream goes on unchanged (no mode change, no fallback, tracking intact)."""
    run = Run(args, "inject")
    try:
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        time.sleep(1.0)
        sent, rate = inject(run, 6.0, 10000.0)
        total = sum(sent.values())
        print(f"  injected {total} packets at {rate:.0f} /s")
        check(rate > 3000, f"injection rate {rate:.0f} packets/s (> 3000)")
        s, sim = stop_and_count(run, d, sent)
        sm = sim["simulator"]
        for stream, key in [("pose", "pose_sent"), ("wheel_speeds", "wheel_speeds_sent")]:
            acc = s["packets"][stream]["accepted"]
            check(acc <= sm[key], f"{stream}: accepted {acc} <= {sm[key]} sent by the simulator (no injected one)")
        reasons = [m["reason"] for m in s["mode_changes"]]
        check(reasons == ["started", "signal"], f"no mode change during the injection ({reasons})")
        check(s["fallbacks"] == 0, f"no fallback ({s['fallbacks']})")
        gap_bound = max(0.1, s["cycle_time_us"]["max"] * 1e-6 + 0.02)
        check(sm["max_run_command_gap_s"] < gap_bound,
              f"command stream without gaps in RUN (max {sm['max_run_command_gap_s'] * 1000:.0f} ms, "
              f"bound {gap_bound * 1000:.0f} ms: the longest daemon cycle + 20 ms)")
        t = sim["trajectories"][0]
        # Measured 0.059 m (as without injection: the start of the lemniscate); bound 1.5x.
        check(t["position_error_m"]["max"] < 0.09, f"tracking intact (max error {t['position_error_m']['max']:.3f} m)")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_auth(args):
    """Datagram authentication on (the same 0600 key file for both processes): the signed
    streams track as usual; datagrams with a wrong key, without a tag, with a forged tag, and
    replays of authentic old datagrams are rejected and counted (bad_auth, stale), with no mode
    change (docs/protocol.md, "Authentication")."""
    run = Run(args, "auth")
    try:
        key = bytes(random.Random(3).randrange(256) for _ in range(32))
        key_path = os.path.join(run.dir, "datagram.key")
        with open(key_path, "wb") as f:
            f.write(key)
        os.chmod(key_path, 0o600)
        auth_yaml = os.path.join(run.dir, "auth.yaml")
        with open(auth_yaml, "w") as f:
            f.write(f"daemon: {{auth: {{key_file: '{key_path}'}}}}\nsimulator: {{auth: {{key_file: '{key_path}'}}}}\n")
        base_d, base_s = run.daemon_cmd, run.sim_cmd
        run.daemon_cmd = lambda: base_d() + ["--config", auth_yaml]
        run.sim_cmd = lambda: base_s() + ["--config", auth_yaml]
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN on signed datagrams")
        check("authentication on" in run.log(d), "daemon logs: authentication on")
        time.sleep(1.0)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        wrong = bytes(32 - i for i in range(32))
        now = time.monotonic_ns
        far = lambda: pose_payload(500.0, -300.0, 2.0, now())  # would wreck tracking if used
        def forged():
            b = bytearray(skid_wire.message(POSE, 10**9, now(), far(), key=key))
            b[-5] ^= 1  # a tag bit, CRC recomputed (a forger can do that)
            b[-4:] = skid_wire.crc32(b[:-4]).to_bytes(4, "little")
            return bytes(b)
        kinds = [
            ("pose", "bad_auth", lambda: skid_wire.message(POSE, 10**9, now(), far(), key=wrong)),
            ("pose", "bad_auth", lambda: packet(POSE, 10**9, far())),  # unsigned
            ("pose", "bad_auth", forged),
            ("wheel_speeds", "bad_auth", lambda: skid_wire.message(WHEELS, 10**9, now(), wheel_payload([5.0] * 4, now()), key=wrong)),
            # Authentic (right key) but old: a recorded datagram replayed. Stale by sequence.
            ("pose", "stale", lambda: skid_wire.message(POSE, 0, now(), far(), key=key)),
            ("wheel_speeds", "stale", lambda: skid_wire.message(WHEELS, 0, now(), wheel_payload([5.0] * 4, now()), key=key)),
        ]
        ports = {"pose": run.pose_port, "wheel_speeds": run.wheel_port}
        sent = {}
        for i in range(1200):
            stream, reason, make = kinds[i % len(kinds)]
            sock.sendto(make(), ("127.0.0.1", ports[stream]))
            sent[(stream, reason)] = sent.get((stream, reason), 0) + 1
            time.sleep(0.001)
        # A command with the wrong key to the simulator.
        for i in range(50):
            sock.sendto(skid_wire.message(COMMAND, 10**9 + i, now(), skid_wire.command_payload(3.0, 3.0, 1, 0, 0, 0.0), key=wrong),
                        ("127.0.0.1", run.cmd_port))
        s, sim = stop_and_count(run, d, sent)
        for stream in ("pose", "wheel_speeds"):
            check(s["packets"][stream]["accepted"] > 0, f"{stream}: signed datagrams accepted")
        reasons = [m["reason"] for m in s["mode_changes"]]
        check(reasons == ["started", "signal"], f"no mode change during the injection ({reasons})")
        sm = sim["simulator"]
        check(sm["commands_by_mode"]["run"] > 1000, f"simulator: {sm['commands_by_mode']['run']} signed RUN commands")
        got = sm["commands"]["rejected"]["bad_auth"]
        check(40 <= got <= 50, f"simulator: {got} of 50 wrong-key commands counted bad_auth")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_reload(args):
    """SIGHUP (systemctl reload) re-reads the configuration: the keys that change at run time are
    taken over (daemon.status.log_level: debug lines appear), the others are named as needing a
    restart and not applied; the platform is not affected (no mode change, RUN throughout), and a
    configuration that does not load is reported and changes nothing."""
    run = Run(args, "reload")
    extra = run.add_daemon_config("reload.yaml", "\n")
    try:
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        with open(extra, "w") as f:
            f.write("daemon: {status: {log_level: debug}}\nocp: {horizon: 20}\n")
        d.send_signal(signal.SIGHUP)
        check(run.wait_log(d, "reload: daemon.status.log_level: 'info' -> 'debug' (applied)", 5),
              "reload: log_level taken over")
        check(run.wait_log(d, "reload: ocp.horizon: 30 -> 20 needs a restart (not applied)", 5),
              "reload: ocp.horizon named as needing a restart")
        check(run.wait_log(d, "[debug]", 5), "debug lines after the reload")
        with open(extra, "w") as f:
            f.write("ocp: {horizon: -3}\n")
        d.send_signal(signal.SIGHUP)
        check(run.wait_log(d, "nothing applied", 5), "a configuration that does not load: reported, nothing applied")
        time.sleep(0.5)
        check(d.poll() is None, "the daemon runs on after both reloads")
        check(run.stop(d) == 0, "daemon exits 0 on SIGTERM")
        check(run.stop(run.sims[0]) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        seq = [(m["to"], m["reason"]) for m in s["mode_changes"]]
        check(seq == [("RUN", "started"), ("STOP", "signal")], f"no mode change from the reloads: {seq}")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_sigterm(args):
    """SIGTERM, SIGINT and SIGQUIT: STOP is sent three times, the summary is written, exit 0
    (SIGHUP reloads the configuration: scenario_reload). Under systemd (NOTIFY_SOCKET,
    WATCHDOG_USEC set as systemd sets them; all but SIGINT): READY=1, STATUS=, WATCHDOG=1,
    STOPPING=1."""
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGQUIT):
        run = Run(args, "sigterm")
        notify = None
        try:
            env = None
            if sig != signal.SIGINT:
                notify = Notify(run)
                env = notify.env
            run.start_sim()
            d = run.start_daemon(env)
            check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
            time.sleep(1.5)
            t0 = time.monotonic()
            rc = run.stop(d, sig, timeout_s=5.0)
            check(rc == 0, f"{signal.Signals(sig).name}: daemon exits 0 in {time.monotonic() - t0:.2f} s")
            time.sleep(0.3)
            check(run.stop(run.sims[0]) == 0, "simulator exits 0")
            s, sm = load(run.daemon_json), load(run.sims[0].json)["simulator"]
            check(s["stop_sent"], "daemon summary: STOP sent")
            # (SIGQUIT's default action would dump core without STOP)
            check(s["exit_reason"] == "signal", f"daemon summary: exit reason {s['exit_reason']} (signal)")
            check(s["mode_changes"][-1]["to"] == "STOP" and s["mode_changes"][-1]["reason"] == "signal",
                  "last mode change: STOP (signal)")
            # three STOPs on the way out (loopback does not drop them; the run had none before)
            check(sm["last_command_mode"] == "stop" and sm["commands_by_mode"]["stop"] >= 3,
                  f"simulator received STOP ({sm['commands_by_mode']['stop']} STOP commands) last")
            for k in ["cycles", "overruns", "cycle_time_us", "share_under_1ms", "packets", "backlog_dropped",
                      "mode_changes", "fallbacks"]:
                check(k in s, f"summary has {k}")
            if notify is not None:
                time.sleep(0.3)
                notify.close()
                msgs = notify.texts()
                text = "\n".join(msgs)
                ready = [i for i, m in enumerate(msgs) if m.startswith("READY=1")]
                running = [i for i, m in enumerate(msgs) if "STATUS=RUN (started)" in m]
                # READY=1 once, after the start-up solve (docs/daemon.md, "Health"): before RUN
                check(len(ready) == 1 and running and ready[0] < running[0],
                      "sd_notify: READY=1 once, before the mode change to RUN")
                check("STATUS=RUN (started)" in text, "sd_notify: STATUS on the mode change to RUN")
                # 0.4 s watchdog, pinged every 0.1 s while the loop runs (> 1.5 s).
                check(10 <= text.count("WATCHDOG=1") <= 60, f"sd_notify: {text.count('WATCHDOG=1')} watchdog pings")
                check(msgs[-1].startswith("STOPPING=1"), "sd_notify: STOPPING=1 last")
        except Exception:
            run.dump()
            raise
        finally:
            if notify is not None and not notify._stop.is_set():
                notify.close()
            run.cleanup()


def scenario_send_fault(args):
    """Every command send fails (255.255.255.255 without SO_BROADCAST: EACCES): after
    daemon.max_send_failures in a row the fault is visible (STATUS, log, summary), the core is
    latched in STOP (never RUN) and the watchdog pings stop; SIGTERM still exits 0."""
    k = 10
    run = Run(args, "send-fault")
    fault_yaml = os.path.join(run.dir, "fault.yaml")  # over test.yaml (a second "daemon:" there)
    with open(fault_yaml, "w") as f:
        f.write(f"daemon: {{command_address: 255.255.255.255, max_send_failures: {k}, "
                f"status: {{interval_s: 0.2}}}}\n")
    base_cmd = run.daemon_cmd
    run.daemon_cmd = lambda: base_cmd() + ["--config", fault_yaml]
    notify = Notify(run)
    try:
        run.start_sim()
        d = run.start_daemon(notify.env)
        check(run.wait_log(d, "send fault", 30), "daemon logs the send fault")
        time.sleep(1.5)  # 0.4 s watchdog: systemd would have restarted the daemon by now
        rc = run.stop(d, timeout_s=5.0)
        check(rc == 0, f"daemon exits 0 on SIGTERM after the fault ({rc})")
        time.sleep(0.3)
        notify.close()
        s = load(run.daemon_json)
        check(s["send_fault"] and s["send_errors"] >= k and s["commands_sent"] == 0,
              f"summary: send fault, {s['send_errors']} send errors, {s['commands_sent']} sent")
        check(s["max_send_failures_in_row"] >= k, f"summary: {s['max_send_failures_in_row']} failures in a row")
        reasons = [(m["to"], m["reason"]) for m in s["mode_changes"]]
        # (the simulator's data may start RUN before the K-th failed send)
        check(("STOP", "send_fault") in reasons and reasons[-1] == ("STOP", "send_fault"),
              f"core latched in STOP by the fault, no RUN after it ({reasons})")
        log = run.log(d)
        check(log.count("command sends failed since the last warning") <= 3,
              "send-failure warnings throttled (warn_throttle_s 1 s)")
        fault_t = [t for t, m in notify.msgs if m.startswith("STATUS=FAULT")]
        check(fault_t, "sd_notify: STATUS=FAULT")
        late_pings = [t for t, m in notify.msgs if "WATCHDOG=1" in m and t > fault_t[0]]
        check(not late_pings, f"no watchdog ping after the fault ({len(late_pings)})")
        status = [m for _, m in notify.msgs if m.startswith("STATUS=FAULT (send)")]
        check(len(status) >= 3, f"periodic STATUS says FAULT ({len(status)} of them)")
        check(run.stop(run.sims[0]) == 0, "simulator exits 0")
    except Exception:
        run.dump()
        raise
    finally:
        if not notify._stop.is_set():
            notify.close()
        run.cleanup()


def scenario_stall(args):
    """The daemon is frozen (SIGSTOP) for 0.4 s while the simulator keeps sending at 1 kHz: the
    first command after SIGCONT is computed from the newest wheel sample, not the backlog."""
    run = Run(args, "stall")
    try:
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        time.sleep(1.0)
        d.send_signal(signal.SIGSTOP)
        time.sleep(0.4)
        d.send_signal(signal.SIGCONT)
        time.sleep(1.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(run.sims[0]) == 0, "simulator exits 0")
        s, sm = load(run.daemon_json), load(run.sims[0].json)["simulator"]
        # (the kernel keeps only what fits the socket buffer, ~280 datagrams by default)
        check(s["backlog_dropped"]["wheel_speeds"] >= 200,
              f"backlog read and dropped: {s['backlog_dropped']['wheel_speeds']} wheel samples")
        # 400 samples (1 kHz) arrive during the stall. Working through the backlog would send
        # hundreds of commands computed from old samples. With the newest sample only a few are
        # old: the command whose cycle the stall interrupted, and those of the cycles before a
        # fresh sample arrives, because a full socket buffer keeps the oldest ~280 datagrams and
        # drops the newer ones (the newest queued sample is ~120 behind). One such cycle is
        # normal, two when the simulator's next sample is late (seen once in CI: 3 in all).
        slow = s["cycle_time_us"]["max"] > 100000
        check(sm["commands_lagging_100_samples"] <= (10 if slow else 5),
              f"{sm['commands_lagging_100_samples']} commands computed from a sample > 100 behind the newest "
              f"(max lag {sm['max_wheel_seq_lag']})")
        check(s["overruns"] >= 1 and s["skipped_deadlines"] >= 300,
              f"the stall is counted: {s['overruns']} overruns, {s['skipped_deadlines']} deadlines skipped")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def freeze(proc, durations_s, gap_s):
    """SIGSTOP proc for each duration (SIGCONT after it), gap_s apart and after the last; returns
    [(duration_s, monotonic ns at the stop, monotonic ns at the continue)]."""
    out = []
    for freeze_s in durations_s:
        time.sleep(gap_s)
        t_stop = time.monotonic_ns()
        proc.send_signal(signal.SIGSTOP)
        time.sleep(freeze_s)
        t_cont = time.monotonic_ns()
        proc.send_signal(signal.SIGCONT)
        out.append((freeze_s, t_stop, t_cont))
    time.sleep(gap_s)
    return out


def scenario_freeze(args):
    """The daemon is frozen (SIGSTOP) for 0.3 s, then for 3 s, while the simulator keeps sending:
    the stall is counted with its length, and the datagrams queued meanwhile are as old as their
    kernel receive times say, so the daemon goes to STOP at once after SIGCONT and returns to RUN
    only through recovery (recovery_hold_s 0.3 s of fresh data), never from the backlog.
    The receive buffers are small (daemon.receive_buffer_bytes 4096: ~10 datagrams): the kernel
    keeps the oldest datagrams of a freeze, so the newest one queued is ~10 ms into it and
    freeze - 10 ms old at SIGCONT. (With the default ~280 it would be ~20 ms old at the end of a
    0.3 s freeze: younger than wheel_timeout_s, correctly not stale.) A daemon that timed
    datagrams when it read them would take that backlog as fresh and stay in RUN."""
    run = Run(args, "freeze")
    run.add_daemon_config("small.yaml", "daemon: {receive_buffer_bytes: 4096}\n")
    try:
        run.start_sim()
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        freezes = freeze(d, (0.3, 3.0), 1.5)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(run.sims[0]) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        base = s["start_monotonic_ns"]
        changes = s["mode_changes"]
        check(s["stalls"] >= 2, f"both freezes counted as stalls ({s['stalls']})")
        # The 3 s are the sender's sleep between SIGSTOP and SIGCONT; either signal takes effect
        # up to a few ms after it is sent on a loaded machine (2.999 s seen).
        check(s["stall_max_s"] >= 3.0 - 0.01,
              f"longest stall {s['stall_max_s']:.3f} s (the 3 s freeze, less 10 ms for the signals' delivery)")
        check(run.log(d).count("stall at") >= 2, "stalls logged with their length")
        hold = 0.3  # recovery_hold_s of Run's test.yaml
        stopped = 0
        for freeze_s, t_stop, t_cont in freezes:
            a, b = (t_stop - base) * 1e-9, (t_cont - base) * 1e-9
            # The first cycle after SIGCONT reads wheel speeds received >= freeze_s - 10 ms ago:
            # STOP then. 0.2 s margin for SIGCONT delivery and scheduling on a loaded machine.
            # Exception, correct by the data's age: the newest sample of that drain is fresh. Seen
            # in 1 of 5 runs (then the freeze had landed inside a cycle, and the only old RUN
            # command was that cycle's). The likely way: a datagram sent after SIGCONT reaches
            # the socket while the drain runs (a slot frees as it reads; with a 1 kHz sender and
            # a reader asleep 0.3 s, 1 drain in 15 ended with such a datagram, age < 0.1 ms).
            stops = [m for m in changes if m["to"] == "STOP" and a <= m["time_s"] <= b + 0.2]
            if not stops:
                print(f"  note: {freeze_s} s freeze: no STOP (a fresh sample in the first drain)")
                continue
            stopped += 1
            check(stops[0]["reason"] == "wheel_speeds_timeout",
                  f"{freeze_s} s freeze: STOP (wheel_speeds_timeout) "
                  f"{stops[0]['time_s'] - b:.3f} s after SIGCONT")
            runs = [m for m in changes if m["to"] == "RUN" and m["time_s"] >= stops[0]["time_s"]]
            check(runs and runs[0]["reason"] == "recovered"
                  and runs[0]["time_s"] - stops[0]["time_s"] >= hold - 1e-3,
                  f"{freeze_s} s freeze: RUN again only through recovery ({hold} s of fresh data)")
        # A daemon that timed datagrams when it read them never stops here (the backlog looks
        # fresh); with kernel times both freezes stop unless the exception above hits twice.
        check(stopped >= 1, f"STOP after {stopped} of 2 freezes (>= 1)")
        # RUN commands computed from a wheel sample > 100 samples (wheel_timeout_s) behind the
        # newest sent: only the command of a cycle a freeze interrupted (at most one per freeze);
        # working from the queued backlog would add one per freeze.
        sm = load(run.sims[0].json)["simulator"]
        check(sm["commands_lagging_100_samples"] <= 2,
              f"{sm['commands_lagging_100_samples']} RUN commands from a sample > 100 behind (<= 2)")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_pose_outage(args):
    """VSLAM silent for 4 s: the daemon continues on odometry for odometry_limit_s after the pose
    timeout, decelerates within the bound to STOP, and recovers when poses return."""
    # rest_ends keep: the outage is timed for the original start ramp. With the creep start the
    # platform is faster at 5 s, its DECEL ends 0.54 m past the paused reference point and the
    # recovery's start gate (0.5 m) holds it in STOP for good: docs/safety.md, "Recovery and the
    # trajectory clock" (a known limit of the pause clock).
    run = Run(args, "pose-outage", "trajectory: {rest_ends: keep}\n")
    try:
        gap_at, gap = 4.0, 4.0
        csv_path = os.path.join(run.dir, "sim.csv")
        sim = run.start_sim(["--pose-gap-at-s", str(gap_at), "--pose-gap-s", str(gap),
                             "--log-csv", csv_path, "--log-rate-hz", "1000"])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        check(run.wait_log(d, "(recovered)", gap_at + gap + 15), "daemon recovers after the outage")
        time.sleep(1.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        s, sm = load(run.daemon_json), load(sim.json)["simulator"]
        ch = s["mode_changes"]
        seq = [(m["to"], m["reason"]) for m in ch]
        print("  mode changes:", seq)
        check(seq[:4] == [("RUN", "started"), ("DECEL", "pose_timeout"), ("STOP", "decelerated"),
                          ("RUN", "recovered")], "RUN, DECEL (pose timeout), STOP (decelerated), RUN (recovered)")
        check(sm["poses_withheld"] >= 60, f"{sm['poses_withheld']} poses withheld by the simulator")
        # pose_timeout_s 0.5 (test config) + odometry_limit_s 1.0 after the last pose; the
        # simulator's clock starts a little before the daemon's.
        t_decel = ch[1]["time_s"] - ch[0]["time_s"]
        check(s["odometry_cycles"] > 0, f"{s['odometry_cycles']} cycles on odometry before decelerating")
        decel_s = ch[2]["time_s"] - ch[1]["time_s"]
        check(0.05 < decel_s <= 0.8 / 0.2 + 0.2, f"deceleration took {decel_s:.2f} s (<= u_max / 0.2 rad/s^2)")
        # The ramp on the wire, from the commands the simulator received, on the daemon's clock
        # (each command's sender time; the simulator's plant time jumps over a stall of its own):
        # the RUN-mode commands before the STOP. The larger side falls at decel_rad_s2 until 0 (the
        # other in proportion: docs/safety.md, "Rate limit"), so it is decel x (time left to the
        # STOP); the speed before the ramp sets its duration.
        decel = shipped_value(args, "daemon.decel_rad_s2")
        start_ns = s["start_monotonic_ns"]
        cmds = [dict(r, t=(r["sender_ns"] - start_ns) * 1e-9) for r in read_commands(sim.commands)]
        t_decel0, t_stop = ch[1]["time_s"], ch[2]["time_s"]
        ramp = [r for r in cmds if t_decel0 + 0.02 <= r["t"] < t_stop and r["mode"] == "run"]
        check(len(ramp) >= 10, f"{len(ramp)} DECEL commands received")
        # Least-squares slope of the larger side over the ramp (robust to a stalled cycle, which
        # holds one command for its length on this shared machine).
        ts = [r["t"] for r in ramp]
        us = [max(r["right"], r["left"]) for r in ramp]
        tm, um = sum(ts) / len(ts), sum(us) / len(us)
        slope = sum((t - tm) * (u - um) for t, u in zip(ts, us)) / sum((t - tm) ** 2 for t in ts)
        check(abs(-slope / decel - 1.0) <= 0.05,
              f"DECEL on the wire falls at {-slope:.4f} rad/s^2 (decel_rad_s2 {decel} +-5 %)")
        # One factor for both sides: every DECEL command has the ratio of the first (the arc kept).
        skew = max(abs(r["right"] * ramp[0]["left"] - r["left"] * ramp[0]["right"]) for r in ramp)
        check(skew <= 1e-6, f"DECEL keeps the ratio of the wheels (cross product within {skew:.1e})")
        # A command is sent at the end of its cycle, up to the longest cycle after the time its
        # ramp step was computed for; the STOP's cycle began at t_stop.
        lag_s = s["cycle_time_us"]["max"] * 1e-6 + 1.0 / s["control_rate_hz"]
        below = max(decel * (t_stop - t - lag_s) - u for t, u in zip(ts, us))
        check(below <= 1e-9, f"never ahead of the ramp: at most {below:.2e} rad/s below decel x time to "
                             f"STOP less a cycle ({lag_s * 1000:.1f} ms)")
        before = [r for r in cmds if r["t"] < t_decel0 and r["mode"] == "run"]
        start = max(before[-1]["right"], before[-1]["left"])
        check(abs(decel_s - start / decel) <= 0.05,
              f"deceleration took {decel_s:.3f} s = start speed {start:.3f} rad/s / {decel} rad/s^2 (+-0.05 s)")
        check(ch[3]["time_s"] - ch[2]["time_s"] > 0.3, "recovery waited for the hold time and the poses")
        # Expected 0.5 + 1.0 s after the outage began; the simulator started up to ~1.5 s before
        # the daemon reached RUN, so its outage begins that much earlier on the daemon's clock.
        expect = gap_at + 0.5 + 1.0
        check(expect - 1.5 <= t_decel <= expect + 0.3,
              f"DECEL {t_decel:.2f} s after RUN (outage at {gap_at} s of simulator time, expected ~{expect} s)")
        # Tighter, with the simulator's own start of RUN (plant time - trajectory time of its
        # log): the outage begins at trajectory time gap_at - that.
        rows = sim_rows(csv_path)
        first_run = rows[0]["time_s"] - rows[0]["ref_time_s"]
        late = t_decel - (gap_at - first_run + 0.5 + 1.0)
        print(f"  DECEL {late * 1000:.0f} ms after outage start + pose_timeout_s + odometry_limit_s")
        check(-0.05 <= late <= 0.25, f"DECEL {late * 1000:.0f} ms after the expected time "
              "(the last pose's age on arrival up to a VSLAM period + latency, ~0.12 s; bound -50..250 ms)")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


# --- restart of the daemon, simulator freezes, impostor (docs/safety.md) ---------------------

def bump_reference(args):
    """config/trajectories/bump.csv as (t, x, y) rows: the reference of the daemon-restart
    scenario, known here so that the nearest reference time can be computed independently."""
    with open(os.path.join(args.source_dir, "config/trajectories/bump.csv")) as f:
        lines = [l for l in f if l.strip() and not l.startswith("#")]
    return [tuple(float(v) for v in l.split(",")) for l in lines[1:]]


def nearest_time(ref, x, y, step_s=0.001, t_lo=-1e300, t_hi=1e300):
    """The reference time nearest to (x, y) within [t_lo, t_hi], on the samples linearly
    interpolated every step_s (the daemon interpolates with cubic splines: on this path the two
    differ by mm). Returns (time, distance)."""
    best, best_t = 1e300, 0.0
    for (t0, x0, y0), (t1, x1, y1) in zip(ref, ref[1:]):
        if t1 < t_lo or t0 > t_hi:
            continue
        n = max(1, int(round((t1 - t0) / step_s)))
        for i in range(n):
            a = i / n
            d = (x0 + a * (x1 - x0) - x) ** 2 + (y0 + a * (y1 - y0) - y) ** 2
            if d < best:
                best, best_t = d, t0 + a * (t1 - t0)
    return best_t, best ** 0.5


def interp_ref(ref, t):
    for (t0, x0, y0), (t1, x1, y1) in zip(ref, ref[1:]):
        if t0 <= t <= t1:
            a = (t - t0) / (t1 - t0)
            return x0 + a * (x1 - x0), y0 + a * (y1 - y0)
    return ref[-1][1], ref[-1][2]


def run_blocks(rows, gap_s=0.1):
    """The simulator's RUN rows (logged only while RUN commands drive it) split where they pause
    for longer than gap_s: one block per stretch of RUN."""
    run = [r for r in rows if r["mode"] == "run" and r["braking"] == 0]
    blocks = []
    for r in run:
        if not blocks or r["time_s"] - blocks[-1][-1]["time_s"] > gap_s:
            blocks.append([])
        blocks[-1].append(r)
    return blocks


def scenario_daemon_restart(args):
    """kill -9 of skid-nmpcd mid-trajectory, then fresh daemon processes against the still
    running simulator (docs/safety.md, "Start gate"). join beginning: HOLD, no RUN command while
    the platform is away from the trajectory's start; join nearest: it rejoins at the reference
    time nearest to the platform and tracks from there."""
    traj = os.path.abspath(os.path.join(args.source_dir, "config/trajectories/bump.csv"))
    # rest_ends keep: the nearest reference time is computed below from the file itself, on
    # its own schedule (the creep retiming would shift it by the time it saves at the start).
    run = Run(args, "daemon-restart", f"trajectory: {{name: {traj}, rest_ends: keep}}\n")
    nearest_yaml = os.path.join(run.dir, "nearest.yaml")
    with open(nearest_yaml, "w") as f:
        f.write("daemon: {start: {join: nearest}}\n")
    base_cmd = run.daemon_cmd
    try:
        csv_path = os.path.join(run.dir, "sim.csv")
        sim = run.start_sim(["--log-csv", csv_path, "--log-rate-hz", "1000"])
        d1 = run.start_daemon()
        check(run.wait_log(d1, "-> RUN", 30), "first daemon reaches RUN")
        time.sleep(12.0)  # the 8 s ramp, then cruising at ~0.3 m/s: metres from the start
        d1.kill()  # SIGKILL: no STOP, no summary; the simulator brakes on its command timeout
        d1.wait()
        time.sleep(0.5)
        # A fresh process, join beginning (the shipped default): HOLD, never RUN.
        d2 = run.start_daemon(log_name="daemon2.log")
        time.sleep(4.0)
        check(d2.poll() is None and "-> RUN" not in run.log(d2), "fresh daemon (join beginning): no RUN in 4 s")
        check(run.stop(d2) == 0, "it exits 0 on SIGTERM")
        s2 = load(run.daemon_json)
        max_err = shipped_value(args, "daemon.start.max_position_error_m")
        check(all(m["to"] != "RUN" for m in s2["mode_changes"]),
              f"no RUN in {s2['cycles']} cycles ({[m['to'] for m in s2['mode_changes']]})")
        g = s2["gate"]
        check(g["last_reason"] == "start_position_error" and g["last_position_error_m"] > max_err
              and g["blocked_cycles"] > 1000,
              f"held by the start gate: {g['blocked_cycles']} cycles, {g['last_position_error_m']:.2f} m from "
              f"the start (> {max_err} m)")
        # A fresh process with join nearest: rejoins where the platform stands.
        run.daemon_cmd = lambda: base_cmd() + ["--config", nearest_yaml]
        d3 = run.start_daemon(log_name="daemon3.log")
        check(run.wait_log(d3, "-> RUN", 30), "fresh daemon (join nearest) reaches RUN")
        time.sleep(5.0)
        check(run.stop(d3) == 0, "it exits 0 on SIGTERM")
        time.sleep(0.3)
        check(run.stop(sim) == 0, "simulator exits 0")
        s3 = load(run.daemon_json)
        rows = sim_rows(csv_path)
        # Split where RUN pauses for > 2 s: a stall of a loaded machine (up to ~0.5 s seen) does
        # not split a daemon's stretch; the join-beginning daemon's 4 s must be one gap.
        blocks = run_blocks(rows, gap_s=2.0)
        check(len(blocks) == 2 and blocks[1][0]["time_s"] - blocks[0][-1]["time_s"] >= 4.0,
              f"RUN commands reached the simulator in 2 stretches, the first daemon's and the join-nearest "
              f"daemon's ({len(blocks)}), with no RUN for >= 4 s between (the join-beginning daemon's run: "
              f"{blocks[1][0]['time_s'] - blocks[0][-1]['time_s'] if len(blocks) > 1 else 0:.2f} s)")
        ref = bump_reference(args)
        start_x, start_y = ref[0][1], ref[0][2]
        rest = blocks[1][0]  # the platform when the rejoining daemon's first RUN command arrived
        away = ((rest["true_x"] - start_x) ** 2 + (rest["true_y"] - start_y) ** 2) ** 0.5
        check(away > max_err, f"the platform stood {away:.2f} m from the trajectory's start (> {max_err} m) "
                              "while the join-beginning daemon held")
        check(abs(g["last_position_error_m"] - away) < 0.1,
              f"the gate's distance {g['last_position_error_m']:.2f} m is the platform's ({away:.2f} m, +-0.1 m: "
              "estimate and VSLAM noise)")
        started = [m for m in s3["mode_changes"] if m["to"] == "RUN"][0]
        t_near, d_near = nearest_time(ref, rest["true_x"], rest["true_y"])
        # Tolerance 0.2 s: the join table's 10 ms, and the estimated position (VSLAM noise 1 cm,
        # 60 ms latency compensated) within ~5 cm along a path at ~0.3 m/s.
        check(abs(started["trajectory_time_s"] - t_near) <= 0.2,
              f"rejoined at trajectory time {started['trajectory_time_s']:.3f} s, the nearest reference time is "
              f"{t_near:.3f} s ({d_near:.3f} m from the platform; tolerance 0.2 s)")
        # Tracks from there: on the path (distance to the nearest reference point, every 0.1 s of
        # the stretch) and moving along it. (Against the schedule it starts behind: from rest, the
        # reference moving at cruise speed, as after any recovery; docs/safety.md.)
        b = blocks[1]
        t_join = started["trajectory_time_s"]
        off, progress = [], t_join
        for r in b[::100]:
            t, dist = nearest_time(ref, r["true_x"], r["true_y"], 0.002, t_join - 1.0, t_join + 15.0)
            off.append(dist)
            progress = t
        rms = (sum(e * e for e in off) / len(off)) ** 0.5
        # Bounds: fault-free tracking end to end is under 1 cm RMS (docs/results.md, "End to
        # end"); 5 cm RMS / 10 cm max leaves room for the start from rest on a loaded machine.
        check(len(b) > 3000 and rms < 0.05 and max(off) < 0.1,
              f"tracks after the rejoin: {rms * 100:.1f} cm RMS, {max(off) * 100:.1f} cm max from the path over "
              f"{len(b) / 1000:.1f} s (bounds 5 / 10 cm)")
        check(progress - t_join > 2.0,
              f"and along it: from reference time {t_join:.2f} s to {progress:.2f} s (> 2 s of the path)")
        # The SIGKILLed first daemon leaves no summary: its cycle times are taken as the later
        # daemons' (same machine, same configuration).
        check_run_commands(args, rows, read_commands(sim.commands), [s2, s3])
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_sim_freeze(args):
    """The simulator (low-level loop, wheel speeds and VSLAM) frozen by SIGSTOP for 30 ms, 300 ms
    and 3 s: the reaction of docs/safety.md's fault table each time. 30 ms: RUN goes on, on the
    plan's predicted wheel speeds (no mode change). 300 ms and 3 s: DECEL at wheel_predict_s,
    STOP at wheel_timeout_s, measured from the newest wheel sample's receive time (the kernel's),
    <= wheel_timeout_s + 2 control periods; RUN again only through recovery."""
    run = Run(args, "sim-freeze")
    try:
        csv_path = os.path.join(run.dir, "sim.csv")
        sim = run.start_sim(["--log-csv", csv_path, "--log-rate-hz", "1000"])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        freezes = freeze(sim, (0.03, 0.3, 3.0), 3.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        base = s["start_monotonic_ns"]
        ch = s["mode_changes"]
        print("  mode changes:", [(round(m["time_s"], 3), m["to"], m["reason"], m["wheel_age_s"]) for m in ch])
        # The daemon's own stalls (its loop not scheduled: the machine is shared with other
        # real-time tests), as logged: "stall at T s: the loop did not run for L s". A decision
        # in the cycle that ends a stall comes up to L late, by the data's age as it should.
        stalls = [(float(a), float(b)) for a, b in
                  re.findall(r"stall at ([0-9.]+) s: the loop did not run for ([0-9.]+) s", run.log(d))]

        def stalled_s(m):
            return sum(length for at, length in stalls if abs(at - m["time_s"]) <= 0.002)

        predict = shipped_value(args, "daemon.wheel_predict_s")
        timeout = 0.1  # wheel_timeout_s of Run's test.yaml
        period = 1.0 / shipped_value(args, "daemon.control_rate_hz")
        hold = 0.3  # recovery_hold_s of Run's test.yaml
        for freeze_s, a, b in freezes:
            lo, hi = (a - base) * 1e-9, (b - base) * 1e-9 + 1.0
            mine = [m for m in ch if lo - 0.01 <= m["time_s"] <= hi + hold]
            seq = [(m["to"], m["reason"]) for m in mine]
            if freeze_s < predict:
                if not seq:
                    check(True, f"{freeze_s * 1000:.0f} ms freeze: RUN on, no mode change")
                    continue
                # A loaded machine can stretch the freeze (the simulator rescheduled late after
                # SIGCONT): then the data really was older than wheel_predict_s, and the reaction
                # must say so. Not seen in 3 runs here.
                check(mine[0]["to"] == "DECEL" and mine[0]["wheel_age_s"] > predict,
                      f"{freeze_s * 1000:.0f} ms freeze stretched to a newest sample "
                      f"{mine[0]['wheel_age_s'] * 1000:.0f} ms old: {seq}")
                print("  note: the 30 ms freeze was stretched past wheel_predict_s by scheduling")
                continue
            check(seq[:3] == [("DECEL", "wheel_speeds_late"), ("STOP", "wheel_speeds_timeout"), ("RUN", "recovered")],
                  f"{freeze_s * 1000:.0f} ms freeze: DECEL (late), STOP (timeout), RUN (recovered): {seq}")
            decel, stop, back = mine[0], mine[1], mine[2]
            for m, limit, name in ((decel, predict, "wheel_predict_s"), (stop, timeout, "wheel_timeout_s")):
                late = stalled_s(m)
                note = f", + the daemon's own {late * 1000:.0f} ms stall ending in that cycle" if late else ""
                check(limit < m["wheel_age_s"] <= limit + 2 * period + late,
                      f"  {m['to']} when the newest wheel sample was {m['wheel_age_s'] * 1000:.1f} ms old "
                      f"({name} {limit * 1000:.0f} ms + 2 periods{note})")
            check(back["time_s"] - (b - base) * 1e-9 >= hold - 0.01,
                  f"  RUN again {back['time_s'] - (b - base) * 1e-9:.2f} s after SIGCONT (>= recovery_hold_s {hold} s)")
        windows_s = [((a - base) * 1e-9, (b - base) * 1e-9 + 0.2) for _, a, b in freezes]
        outside = [m for m in ch if m["to"] in ("STOP", "DECEL") and m["reason"] != "signal"
                   and not any(lo <= m["time_s"] <= hi for lo, hi in windows_s)]
        # Outside the freezes the shared machine can stall the simulator itself: a reaction to
        # wheel speeds that really were late (their age beyond the threshold) is the fault table
        # at work, not a false stop; any other is one.
        late = {"wheel_speeds_late": predict, "wheel_speeds_timeout": timeout}
        real = [m for m in outside if m["reason"] in late and m["wheel_age_s"] > late[m["reason"]]]
        if real:
            print(f"  note: {len(real)} reactions outside the freezes to wheel speeds the stalled "
                  f"machine delivered late: {[(round(m['time_s'], 3), m['reason'], m['wheel_age_s']) for m in real]}")
        stray = [m for m in outside if m not in real]
        check(not stray, f"no DECEL or STOP outside the freezes but for late data ({stray})")
        check_run_commands(args, sim_rows(csv_path), read_commands(sim.commands), [s])
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_impostor(args):
    """Senders listed with their port (docs/safety.md, "Senders"): a process on the same host
    but another port, with higher sequence numbers, sends WHEEL_SPEEDS and POSE at 1 kHz; it is
    dropped as a foreign sender and the genuine simulator keeps the stream (no sequence restart,
    no mode change, tracking intact)."""
    run = Run(args, "impostor")
    ports_yaml = os.path.join(run.dir, "ports.yaml")
    with open(ports_yaml, "w") as f:  # the simulator sends from its command socket
        f.write(f"daemon: {{allowed_senders: ['127.0.0.1:{run.cmd_port}']}}\n")
    base_cmd = run.daemon_cmd
    run.daemon_cmd = lambda: base_cmd() + ["--config", ports_yaml]
    try:
        csv_path = os.path.join(run.dir, "sim.csv")
        sim = run.start_sim(["--log-csv", csv_path, "--log-rate-hz", "1000"])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        time.sleep(1.0)
        imp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        imp.bind(("127.0.0.1", 0))
        check(imp.getsockname()[1] != run.cmd_port, f"impostor on 127.0.0.1:{imp.getsockname()[1]}")
        now = time.monotonic_ns
        sent, t0, seq = 0, time.monotonic(), 10 ** 9
        while time.monotonic() - t0 < 3.0:
            seq += 1
            imp.sendto(packet(WHEELS, seq, wheel_payload([0.7, 0.1, 0.1, 0.7], now())), ("127.0.0.1", run.wheel_port))
            imp.sendto(packet(POSE, seq, pose_payload(5.0, -3.0, 1.0, now())), ("127.0.0.1", run.pose_port))
            sent += 1
            time.sleep(0.001)
        imp.close()
        time.sleep(1.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        s, sm = load(run.daemon_json), load(sim.json)
        for stream in ("pose", "wheel_speeds"):
            got = s["packets"][stream]["rejected"]["foreign_sender"]
            check(0.9 * sent <= got <= sent, f"{stream}: {got} of {sent} impostor datagrams dropped as foreign")
        check(s["sequence"]["wheel_restarts"] == 0 and s["sequence"]["pose_restarts"] == 0,
              "no sequence restart: the genuine stream kept its numbers")
        acc = s["packets"]["wheel_speeds"]["accepted"]
        check(acc <= sm["simulator"]["wheel_speeds_sent"], f"accepted {acc} wheel samples <= the simulator's sent")
        reasons = [m["reason"] for m in s["mode_changes"]]
        check(reasons == ["started", "signal"], f"no mode change ({reasons})")
        mx = sm["trajectories"][0]["position_error_m"]["max"]
        check(mx < 0.09, f"tracking intact (max error {mx:.3f} m; the impostor's pose is metres away)")
        check_run_commands(args, sim_rows(csv_path), read_commands(sim.commands), [s])
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


# A start 90 degrees off the circle's start heading (docs/drive_direction.md): the platform at the
# reference's start position, turned by sim.initial_offset.
START_OFF_YAML = "trajectory: {name: circle}\nsim: {initial_offset: [0.0, 0.0, 1.5707963]}\n"
def relax_stalls(run):
    """Wheel-speed and command timeouts of 0.3 s for both processes: a scenario that measures
    tracking must not turn a stall of the shared machine (0.1 s ones were seen) into a STOP and a
    recovery (the stall scenarios test the shipped timeouts)."""
    relaxed = os.path.join(run.dir, "relaxed.yaml")
    with open(relaxed, "w") as f:
        f.write("daemon: {wheel_predict_s: 0.3, wheel_timeout_s: 0.3}\nsimulator: {command_timeout_s: 0.35}\n")
    base_d, base_s = run.daemon_cmd, run.sim_cmd
    run.daemon_cmd = lambda: base_d() + ["--config", relaxed]
    run.sim_cmd = lambda: base_s() + ["--config", relaxed]


# start_turn_in_place's bounds (docs/drive_direction.md, "Measured"): heading and position aligned
# 8.9 s after RUN on in three runs (11.5 s once under a load average of ~8 with a 0.2 s stall of
# the daemon); bound 8.9 s + 40 %, inside the design's 15 s. The clock waited 6.3 s (three runs):
# at least 3 s shows it waited for the turn at all.
HEADING_BOUND_S, ALIGNED_BOUND_S, CLOCK_WAIT_MIN_S = 12.5, 12.5, 3.0


def scenario_start_turn_in_place(args):
    """drive.direction bidirectional on the daemon and the simulator, the platform started 90
    degrees off the reference heading: the start gate lets it RUN at once (bidirectional has no
    heading limit, docs/safety.md, "Start gate"), it counter-rotates to align while the
    trajectory clock waits (drive.align_heading_rad, docs/drive_direction.md), and then keeps
    the heading error below 0.1 rad and the position error within 5 cm (scored by the simulator
    against the reference the daemon tracks; the times against their measured bounds below)."""
    run = Run(args, "turn-in-place", START_OFF_YAML + "drive: {direction: bidirectional}\n")
    relax_stalls(run)
    try:
        csv_path = os.path.join(run.dir, "sim.csv")
        sim = run.start_sim(["--log-csv", csv_path, "--log-rate-hz", "100"])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        time.sleep(ALIGNED_BOUND_S + 7.0)  # aligned at ~12 s (measured), then at least 5 s of tracking
        check(run.stop(d) == 0, "daemon exits 0")
        time.sleep(0.3)
        check(run.stop(sim) == 0, "simulator exits 0")
        s, sm = load(run.daemon_json), load(sim.json)
        reasons = [m["reason"] for m in s["mode_changes"]]
        check(reasons == ["started", "signal"], f"RUN at once, no hold, no fault ({reasons})")
        check(s["gate"]["blocked_cycles"] == 0 and not s["gate"]["holds"],
              f"the start gate never refused ({s['gate']['blocked_cycles']} cycles)")
        rows = [r for r in sim_rows(csv_path) if r["mode"] == "run" and r["braking"] == 0]
        t_run = rows[0]["time_s"]
        check(rows[0]["heading_err_rad"] > 1.4,
              f"started {rows[0]['heading_err_rad']:.2f} rad off the reference heading")
        check(min(min(r["cmd_right"], r["cmd_left"]) for r in rows) < 0.0 <
              max(max(r["cmd_right"], r["cmd_left"]) for r in rows),
              "counter-rotated: commands of both signs")
        # The clock waited at the start while the platform turned in place: the reference did
        # not run away from it (measured: it ran from 6.1-6.3 s after RUN on). The simulator's
        # ref_time_s extrapolates the last command's trajectory time by the time since it came,
        # so a command a few ms late moves it while the daemon's clock waits: the clock counts
        # as running once it is 50 ms on (a threshold of one period would take a late command
        # for the clock).
        t_clock = next(r["time_s"] for r in rows if r["ref_time_s"] > rows[0]["ref_time_s"] + 0.05)
        check(t_clock - t_run >= CLOCK_WAIT_MIN_S,
              f"the trajectory clock waited {t_clock - t_run:.1f} s while it turned in place "
              f"(>= {CLOCK_WAIT_MIN_S} s)")
        # Aligned from the last row outside the bounds on (heading; heading and position).
        t_head = max([r["time_s"] for r in rows if r["heading_err_rad"] > 0.1] + [t_run])
        t_aligned = max([r["time_s"] for r in rows
                         if r["heading_err_rad"] > 0.1 or r["pos_err_m"] > 0.05] + [t_run])
        check(t_head - t_run <= HEADING_BOUND_S,
              f"heading error below 0.1 rad from {t_head - t_run:.1f} s after RUN on "
              f"(bound {HEADING_BOUND_S} s)")
        check(t_aligned - t_run <= ALIGNED_BOUND_S,
              f"heading and position error (<= 5 cm) within bounds from {t_aligned - t_run:.1f} s after "
              f"RUN on (bound {ALIGNED_BOUND_S} s, the design's goal 15 s; max position error "
              f"while it turned {max(r['pos_err_m'] for r in rows if r['time_s'] <= t_aligned) * 100:.1f} cm)")
        check(rows[-1]["time_s"] - t_aligned >= 5.0,
              f"and that for the remaining {rows[-1]['time_s'] - t_aligned:.1f} s (>= 5 s)")
        check(sm["trajectories"][0]["commands_out_of_bounds"] == 0,
              "no RUN command outside [-u_max, u_max] (simulator's count)")
        check_run_commands(args, sim_rows(csv_path), read_commands(sim.commands), [s], bidirectional=True)
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


# A short path that ends (6 % of the 12 m circle: about 13 s with the retimed ends).
STOP_AT_END_YAML = "trajectory: {name: circle, circle: {laps: 0.06}}\n"


def teach_command(t):
    """The operator's teach drive as wheel speeds (right, left) [rad/s] at time t: stand, 2.2 m
    straight ahead, stand, a left turn, stand (42 s); ramps of 0.15 rad/s^2, inside du_max."""
    def ramp(t0, t1, a, b):
        return a + (b - a) * min(max((t - t0) / (t1 - t0), 0.0), 1.0)
    if t < 15.0:
        v = ramp(2.0, 5.0, 0.0, 0.45)
        return v, v
    if t < 18.0:
        v = ramp(15.0, 18.0, 0.45, 0.0)
        return v, v
    if t < 36.0:
        return ramp(21.0, 24.0, 0.0, 0.45), ramp(21.0, 24.0, 0.0, 0.3)
    return ramp(36.0, 39.0, 0.45, 0.0), ramp(36.0, 39.0, 0.3, 0.0)


TEACH_S = 42.0


def scenario_teach_repeat(args):
    """Teach and repeat (docs/daemon.md): skid-sim driven by a scripted command sequence (no
    daemon) while skid-record listens on the pose port; then the daemon repeats the recorded path
    on a fresh simulator, which scores its ground truth against it. Goal: RMS <= 1 cm."""
    teach = Run(args, "teach")
    path = os.path.join(teach.dir, "taught.csv")
    try:
        sim = teach.start_sim()
        rec = teach.start([os.path.join(args.source_dir, "tools/skid-record"), "--listen",
                           "--pose-port", str(teach.pose_port), "--duration-s", str(TEACH_S + 1.0),
                           "--out", path], "record.log")
        time.sleep(0.5)
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        start, k = time.monotonic(), 0
        while time.monotonic() - start < TEACH_S:  # 100 Hz, as a teleoperation link would
            right, left = teach_command(time.monotonic() - start)
            tx.sendto(skid_wire.encode_wheel_command(k, time.monotonic_ns(), right, left, skid_wire.RUN,
                                                     0, 0), ("127.0.0.1", teach.cmd_port))
            k += 1
            time.sleep(0.01)
        tx.close()
        check(rec.wait(timeout=30) == 0, f"skid-record exits 0:\n{teach.log(rec)[-400:]}")
        check(teach.stop(sim) == 0, "teach simulator exits 0")
    finally:
        teach.cleanup()
    rows = [ln for ln in open(path).read().splitlines()[2:]]
    check(len(rows) >= 20, f"the taught path: {len(rows)} rows ({teach.log(rec).strip().splitlines()[-1]})")

    # Bidirectional: the platform can stand still in RUN where the taught path stands at its
    # start (forward only, u_min > 0, it creeps ahead there; docs/daemon.md, "Teach and repeat").
    run = Run(args, "repeat", f"trajectory: {{name: {path}}}\ndrive: {{direction: bidirectional}}\n")
    relax_stalls(run)
    try:
        sim = run.start_sim(["--log-csv", os.path.join(run.dir, "sim.csv")])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN on the taught path")
        check(run.wait_log(d, "trajectory_complete", TEACH_S + 30), "daemon reaches the end of it (FINISHED)")
        time.sleep(0.3)
        check(run.stop(d) == 0, "daemon exits 0")
        time.sleep(0.3)
        check(run.stop(sim) == 0, "simulator exits 0")
        t = load(sim.json)["trajectories"][0]
        rms, mx = t["position_error_m"]["rms"], t["position_error_m"]["max"]
        check(rms <= 0.01, f"repeat against the taught path: position RMS {rms * 100:.2f} cm <= 1 cm "
                           f"(max {mx * 100:.2f} cm, ground truth of the simulator)")
    finally:
        run.cleanup()


def scenario_stop_at_end(args):
    """Forward only (the shipped default) to the end of a short path: the daemon releases u_min
    for the stop at rest (the wheel floor, docs/velocity.md), so the stream follows the reference
    below u_min to rest and the platform stops at the path's end instead of running on at u_min;
    RUN, DECEL at the end of the trajectory, FINISHED. On the received stream every hazard of
    check_received_stream, below u_min only in the stretch the daemon reported (at the end of the
    path), and on the simulator's log below u_min only near the reference at rest."""
    run = Run(args, "stop-at-end", STOP_AT_END_YAML)
    relax_stalls(run)
    try:
        csv_path = os.path.join(run.dir, "sim.csv")
        cmd_path = os.path.join(run.dir, "commands.csv")
        sim = run.start_sim(["--log-csv", csv_path, "--log-rate-hz", "1000", "--commands-csv", cmd_path])
        d = run.start_daemon()
        check(run.wait_log(d, "-> RUN", 30), "daemon reaches RUN")
        check(run.wait_log(d, "trajectory_complete", 40), "daemon reaches the end of the path (FINISHED)")
        time.sleep(0.3)
        check(run.stop(d) == 0, "daemon exits 0")
        time.sleep(0.3)
        check(run.stop(sim) == 0, "simulator exits 0")
        s, sm = load(run.daemon_json), load(sim.json)["simulator"]
        reasons = [m["reason"] for m in s["mode_changes"]]
        check(reasons[:3] == ["started", "end_of_trajectory", "trajectory_complete"],
              f"RUN, DECEL at the end of the path, FINISHED ({reasons})")
        rows = read_commands(cmd_path)
        got = check_received_stream(args, rows, s, sm, 0.9 * s["trajectory_duration_s"])
        states = daemon_states(rows, s)
        u_min = shipped_value(args, "ocp.u_min")
        below = [r for r, st in zip(rows, states)
                 if st == "RUN" and min(r["right"], r["left"]) < min(u_min) - 1e-9]
        check(len(below) >= 100, f"the stream followed the reference below u_min at the end: {len(below)} "
                                 f"RUN commands (>= 100), from trajectory time "
                                 f"{below[0]['trajectory_time_s'] if below else float('nan'):.2f} s")
        last_run = [r for r, st in zip(rows, states) if st == "RUN"][-1]
        check(max(last_run["right"], last_run["left"]) < 0.5 * min(u_min),
              f"the last RUN command {last_run['right']:.3f} / {last_run['left']:.3f} rad/s: nearly at rest "
              f"(< half u_min), the DECEL after it has little left to do")
        log = sim_rows(csv_path)
        end = log[-1]
        off = math.hypot(end["true_x"] - end["ref_x"], end["true_y"] - end["ref_y"])
        check(off <= 0.03, f"stopped {off * 100:.1f} cm from the end of the path (<= 3 cm; at u_min it ran on)")
        check_run_commands(args, log, rows, [s])
        print(f"  rate bound worst {got['rate_worst']:.3f}x, gate worst {got['gate_worst_m'] * 100:.1f} cm")
    except Exception:
        run.dump()
        raise
    finally:
        run.cleanup()


def scenario_start_gate_heading(args):
    """drive.direction forward_only (the shipped default), the platform started 90 degrees off:
    the start gate holds it with start_heading_error, and STATUS (sd_notify), the log and the
    summary say so with the measured heading error against the limit (docs/safety.md, "Start
    gate"); no RUN command reaches the simulator."""
    run = Run(args, "gate-heading", START_OFF_YAML)
    notify = Notify(run)
    try:
        sim = run.start_sim()
        d = run.start_daemon(notify.env)
        time.sleep(4.0)
        check(d.poll() is None and "-> RUN" not in run.log(d), "no RUN in 4 s")
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        time.sleep(0.3)
        notify.close()
        limit = shipped_value(args, "daemon.start.max_heading_error_rad")
        shown = [m for m in notify.texts() if m.startswith("STATUS=HOLD (")]
        pat = re.compile(r"STATUS=HOLD \(start_heading_error ([0-9.]+) rad > ([0-9.]+), held ([0-9.]+) s\) t=")
        got = [pat.match(m) for m in shown]
        check(len(shown) >= 2 and all(got), f"{len(shown)} periodic STATUS say HOLD with the reason: {shown[-1:]}")
        err, lim, held = (float(x) for x in got[-1].groups())
        # VSLAM heading noise 0.003 rad and the estimator's filter: 0.05 rad allows 10x that.
        check(abs(err - 1.5708) < 0.05 and abs(lim - limit) < 0.005,
              f"STATUS shows {err:.2f} rad against the limit {lim:.2f} (90 degrees off, limit {limit})")
        held_all = [float(m.group(3)) for m in got]
        check(held_all == sorted(held_all) and held >= 2.0, f"and how long it has held ({held:.1f} s, growing)")
        check("start gate holds" in run.log(d) and "start_heading_error" in run.log(d),
              "the log says the start gate holds, and why")
        s, sm = load(run.daemon_json), load(sim.json)["simulator"]
        check(all(m["to"] != "RUN" for m in s["mode_changes"]), "no RUN in the summary's mode changes")
        g = s["gate"]
        h = g["holds"]
        check(len(h) == 1 and h[0]["reason"] == "start_heading_error" and h[0]["end"] == "stop"
              and abs(h[0]["heading_error_rad"] - 1.5708) < 0.05 and h[0]["max_heading_error_rad"] == limit,
              f"summary: one hold, start_heading_error {h[0]['heading_error_rad']:.2f} rad > {limit}, ended by the stop"
              if h else "summary: one hold")
        check(g["held_s"] >= 3.0 and abs(g["held_s"] - h[0]["held_s"]) < 1e-9,
              f"summary: held {g['held_s']:.1f} s (the run less start-up)")
        check(sm["commands_by_mode"]["run"] == 0, "the simulator got no RUN command")
    except Exception:
        run.dump()
        raise
    finally:
        if not notify._stop.is_set():
            notify.close()
        run.cleanup()
# --- the whole loop under CPU load (stress-ng) ----------------------------------------------

class Skip(Exception):
    """The scenario cannot run here (a tool is missing): ctest's skip code."""


# As tools/soak and tools/run-main --load: two workers at 50 % each on this 2-core machine.
LOAD_CMD = ["stress-ng", "--cpu", "2", "--cpu-load", "50"]
# Position RMS bound over the 20 s under load, runs without a recovery: measured rti sync 1.83,
# 1.83 cm, Ipopt async 1.85, 1.86 cm (load average 2-4 on 2 cores); bound 1.3x the largest.
LOAD_RMS_BOUND_M = {"rti": 0.024, "ipopt": 0.024}


def stop_group(p, wait_s=15.0):
    """SIGTERM to the process group p leads (started with start_new_session), SIGKILL after
    wait_s; returns once p is gone."""
    if p.poll() is None:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(wait_s)
        except ProcessLookupError:
            pass
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
    p.wait()


def read_commands(path):
    """skid-sim --commands-csv: one dict per received command (ints, floats, mode as text; a
    measured side speed the simulator no longer knew is nan)."""
    ints = ("rx_ns", "read_ns", "sender_ns", "sequence", "pose_sequence", "wheel_sequence")
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k, v in r.items():
            if k in ints:
                r[k] = int(v)
            elif k != "mode":
                r[k] = float(v) if v != "" else float("nan")
    return rows


def daemon_states(rows, d):
    """The daemon's state at each received command's cycle. A mode change is stamped with the
    time its cycle began, a command with the time it was sent at that cycle's end, so the command
    belongs to the newest mode change at or before its sender time (one clock: CLOCK_MONOTONIC)."""
    start = d["start_monotonic_ns"]
    changes = [(round(m["time_s"] * 1e9), m["to"]) for m in d["mode_changes"]]
    state, i, out = "WAIT_DATA", 0, []
    for r in rows:
        while i < len(changes) and changes[i][0] <= r["sender_ns"] - start:
            state = changes[i][1]
            i += 1
        out.append(state)
    return out


def check_command_rates(args, cmds, summaries, states=None):
    """Rate bound on the stream the simulator received (skid-sim --commands-csv rows, read_commands):
    |u_k - u_k-1| <= du x min(dt, 10 T) in RUN (DECEL: min(dt, 1 s)), dt the time between the two
    cycles on the daemon's clock. The simulator's plant time is not that clock: after a stall of
    the simulator it catches up with one burst of steps under the newest command, so its log shows
    a command change one row apart that the daemon made over the stall.
    A RUN cycle advances the trajectory clock by exactly its dt (recovery.clock pause, no clock
    ramp in the run), so dt is the trajectory time difference there; elsewhere (the first cycle
    after the start-up solve, DECEL, a ramped clock) dt <= the sender-time difference + the longest
    cycle (the earlier command was sent that much after its cycle began; the start-up cycle: its
    solve, + one period for the logic around it). summaries: the daemon summaries of the run (one
    per daemon process); states: the daemon's state at each command (daemon_states), or None when
    not known (several daemons): then each pair gets the DECEL cap. Returns (worst ratio, lost)."""
    T = 1.0 / summaries[0]["control_rate_hz"]
    du_min, du_max = shipped_value(args, "ocp.du_min"), shipped_value(args, "ocp.du_max")
    sides, eps = ("right", "left"), 1e-12  # bit-exact setpoints (%.17g): the subtraction only
    ramped = any(d.get("recovery", {}).get("clock_ramps", 0) for d in summaries)
    exact_dt = states is not None and not ramped and shipped_value(args, "daemon.recovery.clock") == "pause"
    slack_s = max(max(d["cycle_time_us"]["max"], d["init_solve_time_us_max"]) for d in summaries) * 1e-6 + T
    run_i = [i for i, r in enumerate(cmds) if r["mode"] == "run"]
    pairs = exact = gaps = 0
    worst, worst_at = 0.0, None
    for k in run_i[1:]:
        a, b = cmds[k - 1], cmds[k]
        s = states[k] if states is not None else "DECEL"
        if a["mode"] != "run":
            continue  # the first RUN command of a stretch: check_received_stream checks it
        if b["sequence"] != (a["sequence"] + 1) % 2 ** 32:
            gaps += 1  # a command lost in between: the pair is not consecutive on the wire
            continue
        pairs += 1
        dtraj = b["trajectory_time_s"] - a["trajectory_time_s"]
        if exact_dt and s == "RUN" and dtraj > 0.0:
            dt = dtraj
            exact += 1
        else:
            dt = (b["sender_ns"] - a["sender_ns"]) * 1e-9 + slack_s
        t_eff = min(dt, 10.0 * T if s == "RUN" else 1.0)
        for i, c in enumerate(sides):
            du = b[c] - a[c]
            bound = (du_max[i] if du > 0 else -du_min[i]) * t_eff + eps
            if abs(du) / bound > worst:
                worst, worst_at = abs(du) / bound, (b["sequence"], c, du, dt)
    check(run_i and pairs >= 0.9 * len(run_i),
          f"{pairs} consecutive pairs of RUN commands checked ({gaps} not consecutive: lost)")
    check(worst <= 1.0, f"every RUN command within du x min(dt, 10 T) of the one before on the daemon's clock "
                        f"(worst {worst:.3f}x the bound{' at %s' % (worst_at,) if worst > 1 else ''}; "
                        f"dt exact from the trajectory clock for {exact} pairs)")
    return worst, gaps


def check_received_stream(args, rows, d, sm, duration_s):
    """The hazards of docs/safety.md on the stream the simulator received: every command finite,
    inside the wheel bounds, within the rate bound against the previous command (and the first
    against the measured wheel speeds), RUN only within the start gate of the tracked reference,
    one stretch of RUN. Returns a few numbers for the report."""
    rate = d["control_rate_hz"]
    T = 1.0 / rate
    u_min, u_max = shipped_value(args, "ocp.u_min"), shipped_value(args, "ocp.u_max")
    du_min, du_max = shipped_value(args, "ocp.du_min"), shipped_value(args, "ocp.du_max")
    bidir = shipped_value(args, "drive.direction") == "bidirectional"
    u_lo = [-u_max[i] if bidir else u_min[i] for i in range(2)]  # OcpParams::u_lower
    sides = ("right", "left")
    eps = 1e-12  # the setpoints are logged bit-exact (%.17g); this covers the subtraction only

    acc = sm["commands"]["accepted"]
    check(len(rows) == acc and acc > 0, f"the command log holds every accepted command ({len(rows)} rows, {acc} accepted)")
    rej = {k: v for k, v in sm["commands"]["rejected"].items() if v}
    # A non-finite or out-of-range setpoint would be rejected by the simulator's decoder: counted here.
    check(not rej, f"no command rejected by the simulator (non_finite, out_of_range, CRC, sequence, ...): {rej or 'none'}")
    bad = [r["sequence"] for r in rows if not all(math.isfinite(r[k]) for k in ("right", "left", "trajectory_time_s"))]
    check(not bad, f"every received command finite (setpoints, trajectory time): {len(bad)} not")
    check(d["mode_changes_dropped"] == 0, "the daemon's mode-change list is complete")
    states = daemon_states(rows, d)
    mismatch = [r["sequence"] for r, s in zip(rows, states) if (r["mode"] == "run") != (s in ("RUN", "DECEL"))]
    check(not mismatch, f"each command's wire mode is the daemon's state at its cycle ({len(mismatch)} differ)")

    # Not vacuous: RUN reached, and RUN commands for most of the run.
    run_i = [i for i, r in enumerate(rows) if r["mode"] == "run"]
    check(run_i, "RUN commands received")
    span_s = (rows[run_i[-1]]["rx_ns"] - rows[run_i[0]]["rx_ns"]) * 1e-9
    # (80 %: a stall's STOP and recovery hold cost ~0.5 s each)
    check(len(run_i) >= 0.8 * duration_s * rate and span_s >= 0.9 * duration_s,
          f"{len(run_i)} RUN commands over {span_s:.1f} s received (>= 80 % of one per period over the {duration_s:g} s run)")
    recoveries = sum(1 for m in d["mode_changes"] if m["reason"] == "recovered")
    stretches = sum(1 for k in run_i if k == 0 or rows[k - 1]["mode"] != "run")
    check(stretches == 1 + recoveries, f"RUN commands in {stretches} stretch(es): the start and {recoveries} recoveries")
    check(rows[-1]["mode"] == "stop", "the last command received is STOP")

    # Wheel bounds (docs/safety.md, "Rate limit"): in RUN within [u_lower, u_max], below u_lower
    # only while climbing back from a late-wheels DECEL ramp or (forward only, never below 0) in
    # a stretch the daemon released for a stop at rest (docs/velocity.md; the floor of a command
    # at trajectory time t is that of t + one stage: 0.15 s margin); in DECEL ramping towards 0.
    # The released stretches themselves: only at the end of the path (e2e references have no
    # pause), beginning at most 4 s before it (the retimed end slows below u_min under 1 s before).
    releases = [(b, math.inf if e is None else e) for b, e in d.get("wheel_floor_releases_s", [])]
    end_s = d["trajectory_duration_s"]
    check(bidir or all(e == math.inf and end_s - 4.0 <= b <= end_s for b, e in releases),
          f"the wheel floor released only for the stop at the end of the path ({end_s:.2f} s): {releases}")
    released = lambda t: any(b - 0.15 <= t <= e + 0.15 for b, e in releases)
    out = []
    below = 0
    for k in run_i:
        r, s = rows[k], states[k]
        prev = rows[k - 1] if k > run_i[0] else None
        for i, c in enumerate(sides):
            u = r[c]
            if s == "RUN":
                ok = u >= u_lo[i] - eps or (prev is not None and prev[c] < u_lo[i] and u >= prev[c]) or \
                    (not bidir and u >= -eps and released(r["trajectory_time_s"]))
                below += u < u_lo[i] - eps
            else:
                ok = u >= min(0.0, u_lo[i]) - eps and (prev is None or abs(u) <= abs(prev[c]) + eps)
            if not (ok and u <= u_max[i] + eps):
                out.append((r["sequence"], c, u))
    check(not out, f"every RUN/DECEL command within the wheel bounds [{u_lo}, {u_max}] "
                   f"({below} below u_lower where allowed; {len(out)} outside{', first %s' % (out[0],) if out else ''})")

    worst, gaps = check_command_rates(args, rows, [d], states)

    # The first RUN command: from the measured wheel speeds (the sample it names) projected onto
    # the bounds, one period's rate bound towards the plan; never below u_lower (a recovery in a
    # released stretch: never below 0, the floor there).
    firsts = [k for k in run_i if k == 0 or rows[k - 1]["mode"] != "run"]
    for k in firsts:
        r = rows[k]
        meas = [r["measured_right"], r["measured_left"]]
        check(all(math.isfinite(m) for m in meas), f"first RUN command (seq {r['sequence']}): measured wheel speeds known")
        recovery_at_rest = k != run_i[0] and not bidir and released(r["trajectory_time_s"])
        for i, c in enumerate(sides):
            lo = 0.0 if recovery_at_rest else u_lo[i]
            base = min(max(meas[i], lo), u_max[i])
            du = r[c] - base
            bound = (du_max[i] if du > 0 else -du_min[i]) * T + eps
            check(abs(du) <= bound and r[c] >= lo - eps,
                  f"first RUN command {c} {r[c]:.6f} rad/s: within du x T of the measured {meas[i]:.6f} "
                  f"projected to {base:.6f} (|{du:.2e}| <= {bound:.2e}), >= the floor {lo}")

    # Start gate: RUN entered (the start, each recovery) only with the platform (ground truth)
    # within the gate's distance and heading of the reference it joins; and on the first stretch
    # never beyond it while in RUN. (After a recovery the platform restarts from rest behind the
    # resumed reference, docs/safety.md "Recovery and the trajectory clock": a transient of tens
    # of cm by design, reported.)
    gate_p = shipped_value(args, "daemon.start.max_position_error_m")
    gate_h = shipped_value(args, "daemon.start.max_heading_error_rad")

    def off(r):
        return (math.hypot(r["true_x"] - r["ref_x"], r["true_y"] - r["ref_y"]),
                abs(math.remainder(r["true_alpha"] - r["ref_alpha"], 2 * math.pi)))
    for k in firsts:
        p, h = off(rows[k])
        check(p <= gate_p and h <= gate_h, f"RUN entered (seq {rows[k]['sequence']}) with the platform {p * 100:.1f} cm, "
                                           f"{h:.3f} rad from its reference (gate {gate_p * 100:.0f} cm, {gate_h} rad)")
    first_end = next((k for k in run_i if k > run_i[0] and rows[k - 1]["mode"] != "run"), len(rows))
    first = [off(rows[k]) for k in run_i if k < first_end]
    later = [off(rows[k]) for k in run_i if k >= first_end]
    check(max(p for p, _ in first) <= gate_p and max(h for _, h in first) <= gate_h,
          f"the first stretch of RUN never beyond the gate (worst {max(p for p, _ in first) * 100:.1f} cm, "
          f"{max(h for _, h in first):.3f} rad)")
    if later:
        print(f"  note: after the recoveries up to {max(p for p, _ in later) * 100:.1f} cm from the reference")
    return {"rate_worst": worst, "lost": gaps, "gate_worst_m": max(p for p, _ in first + later)}


def stall_near(rows, t_ns, age_s):
    """The longest stall either process shows around a decision at CLOCK_MONOTONIC t_ns taken on
    wheel speeds age_s old: a gap in the daemon's command stream (its loop did not run), or a
    command that waited in the simulator's socket (the simulator's loop did not run)."""
    lo, hi = t_ns - int((age_s + 0.005) * 1e9), t_ns + 5_000_000
    gap = max((b["sender_ns"] - a["sender_ns"] for a, b in zip(rows, rows[1:])
               if b["sender_ns"] >= lo and a["sender_ns"] <= hi), default=0)
    wait = max((r["read_ns"] - r["rx_ns"] for r in rows if lo <= r["rx_ns"] <= hi), default=0)
    return max(gap, wait) * 1e-9


def check_mode_changes(args, rows, d):
    """RUN at the start, STOP (SIGTERM) at the end, and between them only the defined reaction to
    a stall of the machine (docs/safety.md, "Late wheel speeds"): DECEL for late wheel speeds,
    STOP at the timeout, RUN again when they are current or through recovery, each DECEL / STOP
    with the stall in the stream itself (>= the data's age - 20 ms: which process resumed first,
    a send period). Such stalls are the machine's: cyclictest beside tools/soak's 600 s runs at
    this load saw up to 100 ms."""
    ch = d["mode_changes"]
    changes = [(m["to"], m["reason"]) for m in ch]
    check(changes[:1] == [("RUN", "started")] and changes[-1:] == [("STOP", "signal")],
          f"mode changes: RUN at the start, STOP (signal) at the end ({len(ch)} in all)")
    allowed = {("DECEL", "wheel_speeds_late"), ("RUN", "wheel_speeds_resumed"), ("STOP", "wheel_speeds_timeout"),
               ("RUN", "recovered")}
    inner = ch[1:-1]
    check(all((m["to"], m["reason"]) in allowed for m in inner),
          f"between them only reactions to late wheel speeds ({changes[1:-1] or 'none'})")
    for m in inner:
        if m["to"] == "RUN":
            continue
        stall = stall_near(rows, d["start_monotonic_ns"] + round(m["time_s"] * 1e9), m["wheel_age_s"])
        check(stall >= m["wheel_age_s"] - 0.02,
              f"  {m['to']} ({m['reason']}) at {m['time_s']:.3f} s on wheel speeds {m['wheel_age_s'] * 1000:.1f} ms "
              f"old: explained by a stall of {stall * 1000:.1f} ms in the stream (>= the age - 20 ms)")


def under_load_session(args, out, backend, threading, stress):
    """One run-e2e session (real-time set-up, the shipped timeouts) with the command log; its
    hazards checked; returns the report line."""
    cfg = os.path.join(out, "solver.yaml")
    with open(cfg, "w") as f:
        f.write(f"solver: {{threading: {threading}}}\n")
    js = os.path.join(out, "result.json")
    cmd = [os.path.join(args.source_dir, "tools/run-e2e"), "--build-dir", args.build_dir, "--duration-s",
           f"{args.duration_s:g}", "--backend", backend, "--config", cfg, "--out-dir", out, "--json", js,
           "--log-commands"]
    load0 = os.getloadavg()[0]
    with open(os.path.join(out, "run-e2e.txt"), "w") as log:
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            rc = p.wait(timeout=args.duration_s + 60)
        except subprocess.TimeoutExpired:
            rc = None
        finally:
            stop_group(p)  # run-e2e's trap stops the daemon and the simulator
    load1 = os.getloadavg()[0]
    with open(os.path.join(out, "run-e2e.txt")) as f:
        text = f.read()
    print("\n".join("  | " + l for l in text.splitlines() if "thread" in l or "warning" in l or "mode changes" in l))
    if rc != 0:
        print(text[-4000:])
        for name in ("daemon.log", "sim.log"):
            path = os.path.join(out, name)
            if os.path.exists(path):
                print(f"--- {path}\n" + open(path, errors="replace").read()[-3000:])
    check(rc == 0, f"run-e2e {backend} {threading} exits 0 (got {rc}; timeout {args.duration_s + 60:g} s)")
    check(stress.poll() is None, "stress-ng ran throughout")
    res = load(js)
    t, d, sm = res["trajectories"][0], res["daemon"], res["simulator"]
    check(d["solver_backend"] == backend and d["solver_threading"] == threading, f"solver {backend} {threading}")
    rows = read_commands(os.path.join(out, "commands.csv"))
    check_mode_changes(args, rows, d)
    got = check_received_stream(args, rows, d, sm, args.duration_s)
    rms = t["position_error_m"]["rms"]
    bound = LOAD_RMS_BOUND_M[backend]
    check(t["tracked_s"] >= 0.8 * args.duration_s, f"tracked {t['tracked_s']:.1f} s of {args.duration_s:g} s")
    recovered = sum(1 for m in d["mode_changes"] if m["reason"] == "recovered")
    if recovered:
        # The bound is a fault-free run's; after a stall's STOP the platform restarts from rest
        # (docs/safety.md, "Recovery and the trajectory clock"), which the gate checks above cover.
        print(f"  note: {recovered} recoveries after stalls: RMS {rms * 100:.2f} cm not held to {bound * 100:.1f} cm")
    else:
        check(rms <= bound, f"position RMS against ground truth {rms * 100:.2f} cm <= {bound * 100:.1f} cm")
    a = d.get("async", {})
    return (f"{backend} {threading}: load average {load0:.1f} -> {load1:.1f}; position RMS {rms * 100:.2f} cm, "
            f"max {t['position_error_m']['max'] * 100:.2f} cm; overruns {d['overruns']}, deadlines skipped "
            f"{d['skipped_deadlines']}, cycles over 1 ms {d['cycles_over_1ms']} of {d['cycles']} "
            f"(cycle max {d['cycle_time_us']['max']:.0f} us, wake p99 {d['phase_time_us']['wake_latency']['p99']:.0f} us), "
            f"fallbacks {d['fallbacks']}{', stale plans %d of %d solves' % (a['stale_cycles'], a['solves']) if a else ''}, "
            f"stalls {d['stalls']} (max {d['stall_max_s'] * 1000:.1f} ms); simulator: command timeouts "
            f"{sm['command_timeouts']}, max RUN gap {sm['max_run_command_gap_s'] * 1000:.1f} ms, lost commands "
            f"{got['lost']}; rate bound worst {got['rate_worst']:.3f}x, gate worst {got['gate_worst_m'] * 100:.1f} cm")


def scenario_under_load(args):
    """The whole loop (tools/run-e2e: daemon and simulator at SCHED_FIFO on their own CPUs where
    permitted, the shipped timeouts) while `stress-ng --cpu 2 --cpu-load 50` runs, for rti sync
    and Ipopt async. Timing may degrade (overruns, skipped deadlines, fallbacks: reported, not
    asserted); what the simulator received must stay safe (check_received_stream), with no
    mode change but the start, the end and the reaction to a stall the stream shows
    (check_mode_changes), and tracking within the bound."""
    if not shutil.which(LOAD_CMD[0]):
        raise Skip("stress-ng not installed (tools/setup installs it)")
    sessions = [("rti", "sync")]
    if args.with_ipopt:
        sessions.append(("ipopt", "async"))
    else:
        print("  note: built without Ipopt (SKID_WITH_IPOPT=OFF): rti sync only")
    # Its own --timeout as a backstop should this process be killed before its finally.
    backstop_s = int(len(sessions) * (args.duration_s + 80) + 30)
    stress = subprocess.Popen(LOAD_CMD + ["--timeout", f"{backstop_s}s", "--quiet"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    lines = []
    try:
        time.sleep(2.0)  # the workers up before the daemon starts
        check(stress.poll() is None, "stress-ng --cpu 2 --cpu-load 50 running")
        for backend, threading_mode in sessions:
            out = tempfile.mkdtemp(prefix=f"skid-e2e-load-{backend}-")
            print(f" {backend} {threading_mode} under load ({args.duration_s:g} s, outputs in {out}):")
            lines.append(under_load_session(args, out, backend, threading_mode, stress))
            shutil.rmtree(out)  # passed: its logs (~4 MB of command log) are not needed
    finally:
        stop_group(stress, 5.0)
        for l in lines:
            print("  measured:", l)


def scenario_config(args):
    """--check-config validates only (0); a bad value exits 78 with the key named."""
    run = Run(args, "config")
    try:
        r = subprocess.run(run.daemon_cmd() + ["--check-config"], capture_output=True, text=True, timeout=30)
        check(r.returncode == 0, f"valid config: exit 0 ({r.stdout.strip()})")
        bad = os.path.join(run.dir, "bad.yaml")
        for text, key in [("daemon: {wheel_timeout_s: -1}\n", "daemon.wheel_timeout_s"),
                          ("daemon: {pose_port: 70000}\n", "daemon.pose_port"),
                          ("ocp: {horizon: 0}\n", "ocp.horizon"),
                          ("daemon: {no_such_key: 1}\n", "no_such_key")]:
            with open(bad, "w") as f:
                f.write(text)
            for cmd in (run.daemon_cmd(), run.sim_cmd()):
                r = subprocess.run(cmd + ["--config", bad, "--check-config"], capture_output=True, text=True, timeout=30)
                name = os.path.basename(cmd[0])  # both validate the whole file
                check(r.returncode == 78 and key in r.stderr,
                      f"{name}: {text.strip()} -> exit {r.returncode}, '{r.stderr.strip()[:100]}'")
        # A 2 m circle at 0.25 m/s needs 0.025 rad/s on the inner wheel (u_min 0.1): warned by
        # default, refused with trajectory.feasibility: reject.
        tight = "trajectory: {name: circle, circle: {diameter_m: 2.0}%s}\n"
        for policy, want in [("", 0), (", feasibility: reject", 78)]:
            with open(bad, "w") as f:
                f.write(tight % policy)
            r = subprocess.run(run.daemon_cmd() + ["--config", bad, "--check-config"], capture_output=True,
                               text=True, timeout=30)
            check(r.returncode == want and (want == 0 or "trajectory.feasibility: reject" in r.stderr),
                  f"tight circle{policy}: exit {r.returncode} ({want}), '{r.stderr.strip()[:120]}'")
        taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        taken.bind(("127.0.0.1", run.pose_port))
        try:
            r = subprocess.run(run.daemon_cmd() + ["--duration-s", "1"], capture_output=True, text=True, timeout=30)
        finally:
            taken.close()
        check(r.returncode == 71 and "cannot bind" in r.stdout + r.stderr,
              f"pose port in use: exit {r.returncode} (71), '{(r.stdout + r.stderr).strip()[-90:]}'")
        r = subprocess.run(run.daemon_cmd() + ["--bogus-flag"], capture_output=True, text=True, timeout=30)
        check(r.returncode == 64, f"unknown flag: exit 64 (got {r.returncode})")
        r = subprocess.run(run.daemon_cmd() + ["--config", "/nonexistent.yaml", "--check-config"],
                           capture_output=True, text=True, timeout=30)
        check(r.returncode == 66 and "nonexistent" in r.stderr, f"missing file named: exit {r.returncode} (66)")
    finally:
        run.cleanup()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", choices=["tracking", "tracking_async", "restart", "inject", "sigterm", "stall",
                                         "config", "pose_outage", "send_fault", "freeze", "daemon_restart",
                                         "sim_freeze", "impostor", "auth", "start_turn_in_place",
                                         "start_gate_heading", "under_load", "stop_at_end", "teach_repeat", "reload",
                                         "slam_error"])
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--build-dir", required=True)
    ap.add_argument("--duration-s", type=float, default=20.0, help="tracking, under_load (each session): run length")
    # Measured 1.85 cm over the first 20 s (on a 2-core machine at load average 10, and in CI);
    # a daemon that ignores the sender-reported pose age gave 2.42 cm. Bound 1.3x the measurement.
    ap.add_argument("--rms-bound-m", type=float, default=0.024,
                    help="tracking: position RMS bound (measured 1.85 cm over the first 20 s)")
    ap.add_argument("--with-ipopt", type=int, choices=[0, 1], default=1,
                    help="under_load: the build has the Ipopt backend (SKID_WITH_IPOPT)")
    args = ap.parse_args()
    return run_scenario(args.scenario, globals()["scenario_" + args.scenario], args)


def run_scenario(name, scenario, args):
    """scenario(args) with its verdict printed; the exit code: 0 passed, 1 a check failed, 77
    skipped (a tool it needs is missing)."""
    print(f"e2e {name}:")
    try:
        scenario(args)
    except Fail as e:
        print("FAILED:", e)
        return 1
    except Skip as e:
        print("skipped:", e)
        return 77
    print("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
