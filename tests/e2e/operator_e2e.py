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


def scenario_operator(args):
    run = Run(args, "operator")
    port = e2e.free_ports(1)[0]
    run.add_daemon_config("operator.yaml", f"mission: {{autostart: false}}\n"
                          f"operator: {{listen: 127.0.0.1:{port}, lease_timeout_s: 2.0}}\n")
    pb = proto_module(args.source_dir, tempfile.mkdtemp(prefix="skid-operator-pb-", dir=run.dir))
    try:
        sim = run.start_sim(["--log-csv", os.path.join(run.dir, "sim.csv"), "--log-rate-hz", "100"])
        d = run.start_daemon()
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

        # A second mission at run time: a geometric path of 3 m straight ahead, anchored where
        # the platform stands (start_relative), driven to its end.
        path = pb.LoadMissionRequest(mission_id="ahead", frame=pb.Frame.Value("FRAME_START_RELATIVE"),
                                     points=pb.Points(timed=False, cruise_speed_mps=0.25, point=[
                                         pb.Point(x_m=0.5 * i, y_m=0.0) for i in range(7)]))
        loaded = client.call("LoadMission", path, pb.LoadMissionReply)
        check(loaded.mission_id == "ahead" and abs(loaded.length_m - 3.0) < 0.05 and loaded.duration_s > 10,
              f"LoadMission: '{loaded.mission_id}', {loaded.length_m:.2f} m, {loaded.duration_s:.1f} s, "
              f"feasible {loaded.feasibility.feasible}")
        at = client.status().estimate
        client.command("Start")
        st = client.wait_mode(M.Value("MODE_RUN"), 5.0)
        check(st is not None and st.mission_id == "ahead", "Start: RUN on the loaded mission")
        st = client.wait_mode(M.Value("MODE_FINISHED"), loaded.duration_s + 15.0)
        check(st is not None, f"the mission runs to its end: FINISHED ({st.hold_reason if st else 'timeout'})")
        end_x, end_y = at.x_m + 3.0 * math.cos(at.alpha_rad), at.y_m + 3.0 * math.sin(at.alpha_rad)
        time.sleep(1.0)
        check(run.stop(d) == 0, "daemon exits 0")
        check(run.stop(sim) == 0, "simulator exits 0")
        s = load(run.daemon_json)
        missions = [(m["mission_id"], m["outcome"], m["by"]) for m in s["missions"]]
        check(len(missions) == 2 and missions[0][1] == "aborted" and "e2e station" in missions[0][2]
              and missions[1][:2] == ("ahead", "completed"), f"the summary's mission results: {missions}")
        seq = [(m["to"], m["reason"]) for m in s["mode_changes"]]
        print("  mode changes:", seq)
        check(("RUN", "started") in seq and ("STOP", "paused") in seq and ("RUN", "resumed") in seq
              and ("DECEL", "aborted") in seq, "started, paused, resumed, aborted in the mode changes")
        cmds = read_commands(sim.commands)
        states = check_stream(args, cmds, s)
        first_run = next(i for i, st in enumerate(states) if st == "RUN")
        # The start gate on the received stream: each RUN stretch begins with the platform
        # (ground truth) within the gate of the reference it joins.
        gate_p = shipped_value(args, "daemon.start.max_position_error_m")
        firsts = [i for i, stt in enumerate(states) if stt == "RUN" and (i == 0 or states[i - 1] != "RUN"
                                                                          and states[i - 1] != "DECEL")]
        last = cmds[-1]
        off = math.hypot(last["true_x"] - end_x, last["true_y"] - end_y)
        check(off < 0.05, f"the platform stopped {off * 100:.1f} cm from the end of the path it was given "
                          f"(3 m ahead of where it stood; < 5 cm)")
        # The start-up mission's stretches (the simulator scores against that trajectory).
        abort_ns = s["start_monotonic_ns"] + int(t_abort_s * 1e9)
        firsts = [i for i in firsts if cmds[i]["sender_ns"] < abort_ns]
        for i in firsts:
            r = cmds[i]
            p = math.hypot(r["true_x"] - r["ref_x"], r["true_y"] - r["ref_y"])
            check(p <= gate_p, f"RUN entered (seq {r['sequence']}) {p * 100:.1f} cm from its reference")
        check(first_run > 0 and all(st != "RUN" for st in states[:first_run]), "no RUN before Start")
    except Exception:
        run.dump()
        raise
    finally:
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
