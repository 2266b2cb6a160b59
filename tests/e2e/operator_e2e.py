#!/usr/bin/python3
"""The operator interface end to end (docs/operator.md): skid-nmpcd and skid-sim as real
processes on 127.0.0.1, driven over gRPC by a client that is not ours: Debian's python3-grpcio
with message classes protoc generates from the installed .proto (no stubs of ours).

The mission lifecycle as an operator runs it: the start-up mission waits in HOLD for Start
(mission.autostart false), starts, pauses (the platform at rest, nothing moves however fresh the
data), resumes (back on the path), refuses bad missions and calls without the lease, aborts
(STOP, the mission cleared), then takes a second mission at run time (a path anchored where the
platform stands) and drives it to its end. Asserted on the stream the platform received: every command finite,
within its bounds and the rate bound, RUN entered only within the start gate, no RUN command
while waiting, paused or after the abort."""
import math
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import e2e  # noqa: E402  (the e2e suite's processes and hazard checks)
from e2e import Run, check, load, read_commands, daemon_states, check_command_rates, shipped_value  # noqa: E402


def proto_module(source_dir, out_dir):
    """operator_pb2 from proto/skid/operator/v1/operator.proto (protoc --python_out)."""
    proto_dir = os.path.join(source_dir, "proto")
    subprocess.run(["protoc", f"-I{proto_dir}", f"--python_out={out_dir}",
                    os.path.join(proto_dir, "skid/operator/v1/operator.proto")], check=True)
    sys.path.insert(0, out_dir)
    from skid.operator.v1 import operator_pb2  # noqa: E402
    return operator_pb2


class Client:
    """Unary and stream calls of skid.operator.v1.Operator through grpcio's generic API."""

    def __init__(self, pb, address):
        import grpc
        self.grpc, self.pb = grpc, pb
        self.channel = grpc.insecure_channel(address)
        self.lease = ""

    def call(self, method, request, reply):
        f = self.channel.unary_unary(f"/skid.operator.v1.Operator/{method}",
                                     request_serializer=lambda m: m.SerializeToString(),
                                     response_deserializer=reply.FromString)
        return f(request, timeout=5.0)

    def code_of(self, method, request, reply):
        """(status code name, details) of a call expected to fail; ("OK", "") when it did not."""
        try:
            self.call(method, request, reply)
            return "OK", ""
        except self.grpc.RpcError as e:
            return e.code().name, e.details()

    def status(self):
        return self.call("GetStatus", self.pb.StatusRequest(), self.pb.Status)

    def command(self, method, lease=""):
        req = self.pb.StartRequest(lease_id=lease) if method == "Start" else self.pb.CommandRequest(lease_id=lease)
        return self.call(method, req, self.pb.CommandReply)

    def keep_alive(self):
        if self.lease:
            self.call("KeepAlive", self.pb.LeaseRequest(lease_id=self.lease), self.pb.LeaseReply)

    def wait_mode(self, mode, timeout_s):
        """The status once the daemon is in `mode` (None after timeout_s), the lease kept alive."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.keep_alive()
            st = self.status()
            if st.mode == mode:
                return st
            time.sleep(0.05)
        return None

    def hold(self, s):
        """Waits s seconds, keeping the lease alive (the heartbeat of a commanding station)."""
        end = time.monotonic() + s
        while time.monotonic() < end:
            self.keep_alive()
            time.sleep(0.1)


def check_stream(args, cmds, d):
    """The hazards on every command the simulator received (docs/safety.md): finite; in RUN
    within [u_lower, u_max] (below u_lower only in a released stretch, never below 0); in DECEL
    towards 0 and never above the one before; within the rate bound (check_command_rates); and
    no RUN command outside the daemon's RUN and DECEL."""
    u_min, u_max = shipped_value(args, "ocp.u_min"), shipped_value(args, "ocp.u_max")
    sides = ("right", "left")
    states = daemon_states(cmds, d)
    bad = [r["sequence"] for r in cmds if not all(math.isfinite(r[c]) for c in sides)]
    check(not bad, f"every received command finite ({len(bad)} not)")
    mismatch = [r["sequence"] for r, s in zip(cmds, states) if (r["mode"] == "run") != (s in ("RUN", "DECEL"))]
    check(not mismatch, f"RUN on the wire only in the daemon's RUN and DECEL ({len(mismatch)} other)")
    releases = [(b, math.inf if e is None else e) for b, e in d.get("wheel_floor_releases_s", [])]
    released = lambda t: any(b - 0.15 <= t <= e + 0.15 for b, e in releases)
    out = []
    for k, (r, s) in enumerate(zip(cmds, states)):
        prev = cmds[k - 1] if k > 0 and cmds[k - 1]["mode"] == "run" else None
        for i, c in enumerate(sides):
            u = r[c]
            if s == "RUN":
                ok = (u >= u_min[i] - 1e-12 or (prev is not None and prev[c] < u_min[i] and u >= prev[c])
                      or (u >= -1e-12 and released(r["trajectory_time_s"]))) and u <= u_max[i] + 1e-12
            elif s == "DECEL":
                ok = -1e-12 <= u <= u_max[i] + 1e-12 and (prev is None or u <= prev[c] + 1e-12)
            else:
                ok = u == 0.0
            if not ok:
                out.append((r["sequence"], s, c, u))
    check(not out, f"every command within its state's bounds ({len(out)} outside{', first %s' % (out[0],) if out else ''})")
    check_command_rates(args, cmds, [d], states)
    return states


# A Watch stream read until the process is killed (argv: work dir, port, source dir).
WATCH_FOREVER = """
import sys, tempfile
sys.path.insert(0, sys.argv[3] + "/tests/e2e")
import grpc, operator_e2e
pb = operator_e2e.proto_module(sys.argv[3], tempfile.mkdtemp(dir=sys.argv[1]))
ch = grpc.insecure_channel("127.0.0.1:" + sys.argv[2])
watch = ch.unary_stream("/skid.operator.v1.Operator/Watch", request_serializer=lambda m: m.SerializeToString(),
                        response_deserializer=pb.Status.FromString)
for _ in watch(pb.WatchRequest(rate_hz=50)):
    pass
"""


def straight_path(pb, mission_id, length_m):
    """A geometric path straight ahead of the platform (start_relative), cruise 0.25 m/s."""
    return pb.LoadMissionRequest(mission_id=mission_id, frame=pb.Frame.Value("FRAME_START_RELATIVE"),
                                 points=pb.Points(timed=False, cruise_speed_mps=0.25, point=[
                                     pb.Point(x_m=0.5 * i, y_m=0.0) for i in range(int(length_m / 0.5) + 1)]))


def poll_modes(client, seconds):
    """(mode, mission id) every 50 ms for `seconds`, the lease kept alive."""
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        client.keep_alive()
        st = client.status()
        out.append((st.mode, st.mission_id))
        time.sleep(0.05)
    return out


def scenario_operator(args):
    run = Run(args, "operator")
    port = e2e.free_ports(1)[0]
    # Timeouts relaxed as in the tracking scenarios: this one tests the lifecycle, and a stall of
    # the shared machine must not add a STOP of its own (sim_freeze tests that reaction).
    run.add_daemon_config("operator.yaml", f"mission: {{autostart: false}}\n"
                          f"operator: {{listen: 127.0.0.1:{port}, lease_timeout_s: 2.0}}\n"
                          "daemon: {wheel_timeout_s: 0.3, wheel_predict_s: 0.25, pose_timeout_s: 0.5}\n")
    pb = proto_module(args.source_dir, tempfile.mkdtemp(prefix="skid-operator-pb-", dir=run.dir))
    notify = e2e.Notify(run)  # the daemon under systemd: its sd_notify messages
    try:
        sim = run.start_sim(["--log-csv", os.path.join(run.dir, "sim.csv"), "--log-rate-hz", "100"])
        d = run.start_daemon(notify.env)
        client = Client(pb, f"127.0.0.1:{port}")
        M = pb.Mode
        st = None
        end = time.monotonic() + 20
        while time.monotonic() < end and st is None:
            try:
                st = client.status()
            except client.grpc.RpcError:
                time.sleep(0.2)
        check(st is not None, "the operator interface answers GetStatus")
        time.sleep(2.0)  # fresh data within the start gate all that time
        st = client.status()
        check(st.mode == M.Value("MODE_WAIT_DATA") and st.hold_reason == "waiting for start",
              f"mission.autostart false: HOLD, '{st.hold_reason}', mission {st.mission_id!r}")
        # Waiting for an operator, the service is up: READY=1 before any Start, or systemctl
        # start and the units after it (skid-view) would wait for a mission (docs/daemon.md).
        ready = [m for m in notify.texts() if m.startswith("READY=1")]
        check(len(ready) == 1, f"sd_notify: READY=1 while waiting for Start ({len(ready)} sent)")

        # Bad input changes nothing: a mission with a NaN point, time going back, no lease.
        nan = pb.LoadMissionRequest(points=pb.Points(timed=True, point=[
            pb.Point(t_s=0, x_m=0, y_m=0), pb.Point(t_s=1, x_m=float("nan"), y_m=0), pb.Point(t_s=2, x_m=1, y_m=0)]))
        code, msg = client.code_of("LoadMission", nan, pb.LoadMissionReply)
        check(code == "INVALID_ARGUMENT" and "1" in msg, f"a NaN point refused: {code} {msg!r}")
        back = pb.LoadMissionRequest(points=pb.Points(timed=True, point=[
            pb.Point(t_s=0, x_m=0, y_m=0), pb.Point(t_s=2, x_m=1, y_m=0), pb.Point(t_s=1, x_m=2, y_m=0)]))
        code, msg = client.code_of("LoadMission", back, pb.LoadMissionReply)
        check(code == "INVALID_ARGUMENT" and "2" in msg, f"time going back refused: {code} {msg!r}")
        check(client.status().mode == M.Value("MODE_WAIT_DATA"), "still HOLD after the refusals")

        reply = client.command("Start")
        st = client.wait_mode(M.Value("MODE_RUN"), 5.0)
        check(st is not None, f"Start: RUN ({reply.detail})")
        time.sleep(8.0)
        # Another client holds the lease: a call without it is refused, with it accepted.
        other = Client(pb, f"127.0.0.1:{port}")
        lease = other.call("AcquireLease", pb.AcquireLeaseRequest(client="e2e station"), pb.LeaseReply)
        other.lease = lease.lease_id
        code, msg = client.code_of("Pause", pb.CommandRequest(), pb.CommandReply)
        check(code == "PERMISSION_DENIED", f"Pause without the lease while another holds it: {code} {msg!r}")
        check(client.status().mode == M.Value("MODE_RUN"), "still RUN")
        other.command("Pause", lease.lease_id)
        st = other.wait_mode(M.Value("MODE_STOP"), 6.0)
        check(st is not None and st.paused, "Pause: DECEL, then STOP, paused")
        t_paused = st.progress.trajectory_time_s
        other.hold(2.0)
        st = other.status()
        check(st.mode == M.Value("MODE_STOP") and abs(st.progress.trajectory_time_s - t_paused) < 1e-9,
              f"paused: STOP held, the trajectory clock waits at {t_paused:.2f} s")
        other.command("Resume", lease.lease_id)
        st = other.wait_mode(M.Value("MODE_RUN"), 5.0)
        check(st is not None, "Resume: RUN again")
        other.hold(8.0)
        st = other.status()
        err = math.hypot(st.error.cross_track_m, st.error.along_track_m)
        check(st.mode == M.Value("MODE_RUN") and err < 0.05,
              f"8 s after Resume back on the path: {err * 100:.1f} cm from the reference (< 5 cm)")
        other.command("Abort", lease.lease_id)
        st = other.wait_mode(M.Value("MODE_STOP"), 6.0)
        time.sleep(0.3)
        st = other.status()
        check(st is not None and st.mission_id == "", f"Abort: STOP, the mission cleared ({st.mission_id!r})")
        other.call("ReleaseLease", pb.LeaseRequest(lease_id=lease.lease_id), pb.LeaseReply)
        other.lease = ""
        code, msg = client.code_of("Start", pb.StartRequest(), pb.CommandReply)
        check(code == "FAILED_PRECONDITION", f"Start with no mission refused: {code} {msg!r}")
        t_abort_s = client.status().daemon_time_s

        # Missions at run time, all anchored where the platform stands (start_relative), each
        # preempting the one before: a geometric path straight ahead; a timed trajectory at the
        # platform's speed from its first point (spliced in: no stop); the lease lapsing under it
        # (paused, then resumed); a path from rest (stop first, then started through the gate),
        # driven to its end. A Watch client killed mid-run changes nothing.
        ahead = client.call("LoadMission", straight_path(pb, "ahead", 8.0), pb.LoadMissionReply)
        check(ahead.mission_id == "ahead" and abs(ahead.length_m - 8.0) < 0.05 and ahead.duration_s > 30,
              f"LoadMission: '{ahead.mission_id}', {ahead.length_m:.2f} m, {ahead.duration_s:.1f} s, "
              f"feasible {ahead.feasibility.feasible}")
        client.command("Start")
        st = client.wait_mode(M.Value("MODE_RUN"), 5.0)
        check(st is not None and st.mission_id == "ahead", "Start: RUN on the loaded mission")
        watcher = subprocess.Popen([sys.executable, "-c", WATCH_FOREVER, run.dir, str(port),
                                    args.source_dir], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(6.0)  # at cruise speed
        watcher.kill()   # a client that disconnects without a word (SIGKILL mid-stream)
        watcher.wait()
        # A station takes the lease and starts a timed trajectory at the platform's speed from its
        # first point: it fits, so it is spliced in (no stop).
        other = Client(pb, f"127.0.0.1:{port}")
        lease = other.call("AcquireLease", pb.AcquireLeaseRequest(client="lapsing station"), pb.LeaseReply)
        other.lease = lease.lease_id
        at_speed = pb.LoadMissionRequest(mission_id="splice", frame=pb.Frame.Value("FRAME_START_RELATIVE"),
                                         lease_id=lease.lease_id, points=pb.Points(timed=True, point=[
                                             pb.Point(t_s=0.5 * i, x_m=0.125 * i, y_m=0.0) for i in range(41)]))
        other.call("LoadMission", at_speed, pb.LoadMissionReply)
        reply = other.command("Start", lease.lease_id)
        modes = poll_modes(other, 2.0)
        check(modes and all(m == (M.Value("MODE_RUN"), "splice") for m in modes[3:]) and
              all(m[0] == M.Value("MODE_RUN") for m in modes),
              f"Start of a mission that fits: spliced in, RUN throughout ({sorted(set(modes))}; {reply.detail})")
        # Then the station falls silent: its lease lapses (no KeepAlive for lease_timeout_s) and
        # the mission it started pauses (on_lease_lost: pause).
        other.lease = ""
        t_lapse = time.monotonic()
        st = client.wait_mode(M.Value("MODE_STOP"), 2.0 + 6.0)
        lapse_s = time.monotonic() - t_lapse
        check(st is not None and st.paused and lapse_s >= 1.5,
              f"the station's lease lapses: the mission paused, STOP {lapse_s:.1f} s after its last KeepAlive")
        code, _ = other.code_of("Resume", pb.CommandRequest(lease_id=lease.lease_id), pb.CommandReply)
        check(code == "PERMISSION_DENIED", f"the lapsed lease is worthless: Resume with it {code}")
        client.command("Resume")
        st = client.wait_mode(M.Value("MODE_RUN"), 5.0)
        check(st is not None and st.mission_id == "splice", "Resume (one-shot, the lease free again): RUN")
        time.sleep(3.0)
        # A mission in the map frame that begins 3 m beside the platform: it does not fit, so the
        # platform stops first; then the start gate holds it (it never drives towards a reference
        # metres away).
        st = client.status()
        e = st.estimate
        side_x, side_y = e.x_m - 3.0 * math.sin(e.alpha_rad), e.y_m + 3.0 * math.cos(e.alpha_rad)
        far = pb.LoadMissionRequest(mission_id="far", frame=pb.Frame.Value("FRAME_MAP"), points=pb.Points(
            timed=False, cruise_speed_mps=0.25, point=[
                pb.Point(x_m=side_x + 0.5 * i * math.cos(e.alpha_rad), y_m=side_y + 0.5 * i * math.sin(e.alpha_rad))
                for i in range(7)]))
        client.call("LoadMission", far, pb.LoadMissionReply)
        reply = client.command("Start")
        check("not spliced" in reply.detail, f"Start of a mission that does not fit: {reply.detail}")
        st = client.wait_mode(M.Value("MODE_WAIT_DATA"), 8.0)
        end = time.monotonic() + 3.0  # the gate judges once the data are fresh after the stop
        while st is not None and st.hold_reason != "start gate" and time.monotonic() < end:
            time.sleep(0.05)
            st = client.status()
        check(st is not None and st.mission_id == "far" and st.hold_reason == "start gate",
              f"stopped, then held by the start gate: {st.hold_reason if st else 'no HOLD'}")
        t_held_s = st.daemon_time_s if st else 0.0
        client.hold(2.0)
        st = client.status()
        check(st.mode == M.Value("MODE_WAIT_DATA"), "still held 2 s later")
        # Then a path straight ahead from where it stands, from rest, driven to its end.
        loaded = client.call("LoadMission", straight_path(pb, "last", 2.0), pb.LoadMissionReply)
        t_last_s = client.status().daemon_time_s
        client.command("Start")
        at = None
        worst = 0.0
        end = time.monotonic() + loaded.duration_s + 20.0
        while time.monotonic() < end:
            st = client.status()
            if st.mission_id == "last" and st.mode == M.Value("MODE_RUN"):
                at = at or st
                worst = max(worst, math.hypot(st.error.cross_track_m, st.error.along_track_m))
            if st.mode == M.Value("MODE_FINISHED"):
                break
            time.sleep(0.05)
        check(st.mode == M.Value("MODE_FINISHED"), f"the last mission runs to its end: FINISHED ({st.hold_reason})")
        check(at is not None and worst < 0.05, f"the last mission: at most {worst * 100:.1f} cm from its "
                                              f"reference (< 5 cm)")
        time.sleep(1.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        missions = [(m["mission_id"], m["outcome"], m["by"]) for m in s["missions"]]
        print("  missions:", missions)
        check([m[:2] for m in missions[1:]] == [("ahead", "preempted"), ("splice", "preempted"),
                                                 ("last", "completed")]
              and missions[0][1] == "aborted" and "e2e station" in missions[0][2],
              f"the summary's mission results: {missions}")
        seq = [(m["to"], m["reason"]) for m in s["mode_changes"]]
        print("  mode changes:", seq)
        check(("RUN", "started") in seq and ("STOP", "paused") in seq and ("RUN", "resumed") in seq
              and ("DECEL", "aborted") in seq and ("DECEL", "preempted") in seq,
              "started, paused, resumed, aborted, preempted in the mode changes")
        after_ahead = seq[seq.index(("DECEL", "aborted")):]
        check(sum(1 for m in after_ahead if m[0] == "DECEL") == 4,
              f"from the abort on a DECEL only for it, the lapse, the preemption and the end "
              f"(the splice and the killed Watch client stop nothing): {after_ahead}")
        cmds = read_commands(sim.commands)
        states = check_stream(args, cmds, s)
        first_run = next(i for i, st in enumerate(states) if st == "RUN")
        # The start gate on the received stream: each RUN stretch begins with the platform
        # (ground truth) within the gate of the reference it joins.
        gate_p = shipped_value(args, "daemon.start.max_position_error_m")
        firsts = [i for i, stt in enumerate(states) if stt == "RUN" and (i == 0 or states[i - 1] != "RUN"
                                                                          and states[i - 1] != "DECEL")]
        # The start-up mission's stretches (the simulator scores against that trajectory).
        abort_ns = s["start_monotonic_ns"] + int(t_abort_s * 1e9)
        firsts = [i for i in firsts if cmds[i]["sender_ns"] < abort_ns]
        for i in firsts:
            r = cmds[i]
            p = math.hypot(r["true_x"] - r["ref_x"], r["true_y"] - r["ref_y"])
            check(p <= gate_p, f"RUN entered (seq {r['sequence']}) {p * 100:.1f} cm from its reference")
        check(first_run > 0 and all(st != "RUN" for st in states[:first_run]), "no RUN before Start")
        held = [r for r in cmds if s["start_monotonic_ns"] + t_held_s * 1e9 <= r["sender_ns"]
                <= s["start_monotonic_ns"] + t_last_s * 1e9]
        check(len(held) > 1000 and all(r["mode"] != "run" for r in held),
              f"no RUN command while the mission beside the platform was held ({len(held)} commands)")
        n_ready = sum(m.startswith("READY=1") for m in notify.texts())
        check(n_ready == 1, f"sd_notify: READY=1 once in the whole run, missions and restarts included ({n_ready})")
    except Exception:
        run.dump()
        raise
    finally:
        notify.close()
        run.cleanup()


def main():
    import argparse
    ap = argparse.ArgumentParser()
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--build-dir", required=True)
    args = ap.parse_args()
    return e2e.run_scenario("operator", scenario_operator, args)


if __name__ == "__main__":
    sys.exit(main())
