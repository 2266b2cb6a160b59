#!/usr/bin/python3
"""A fake skid-nmpcd for skid-view's tests (docs/view.md, "Tests"): only the operator
interface's Watch (and GetStatus), served by Debian's python3-grpcio through its generic handler
API, with message classes protoc generates from proto/skid/operator/v1/operator.proto at test
time. It streams a platform on a circle with a known error:

    reference(t) = (R cos wt, R sin wt), heading wt + pi/2, t = time.time() - T0
    estimate     = the reference moved CROSS_TRACK_M to its left (towards the centre) and
                   ALONG_TRACK_M ahead

so that a test can compute what any status carried from the wall clock alone.

    fake_watch_daemon.py --proto-out DIR --source-dir SRC --port P --t0 T0 [--tls-cert C --tls-key K]

prints "port N" once it listens; SIGTERM or SIGKILL ends it."""
import argparse
import math
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent import futures

RADIUS_M = 8.0
OMEGA_RAD_S = 0.2
CROSS_TRACK_M = 0.25
ALONG_TRACK_M = 0.05
HEADING_ERROR_RAD = 0.01
MISSION_ID = "circle-7"
LEASE_HOLDER = "station 2"
CYCLE_P99_US = 420.0
U_MIN_RAD_S, U_MAX_RAD_S = 0.1, 2.5
COMMAND_RIGHT_RAD_S, COMMAND_LEFT_RAD_S = 1.3, 1.1


def proto_module(source_dir, out_dir):
    """operator_pb2 from the project's .proto (protoc --python_out), as tests/e2e does."""
    proto_dir = os.path.join(source_dir, "proto")
    os.makedirs(out_dir, exist_ok=True)
    subprocess.run(["protoc", f"-I{proto_dir}", f"--python_out={out_dir}",
                    os.path.join(proto_dir, "skid/operator/v1/operator.proto")], check=True)
    sys.path.insert(0, out_dir)
    from skid.operator.v1 import operator_pb2  # noqa: E402
    return operator_pb2


def reference_at(t_s):
    """(x, y, alpha) of the reference at t_s seconds after T0."""
    a = OMEGA_RAD_S * t_s
    return RADIUS_M * math.cos(a), RADIUS_M * math.sin(a), a + math.pi / 2


def estimate_at(t_s):
    x, y, h = reference_at(t_s)
    # left of the heading h is (-sin h, cos h); ahead is (cos h, sin h)
    return (x - CROSS_TRACK_M * math.sin(h) + ALONG_TRACK_M * math.cos(h),
            y + CROSS_TRACK_M * math.cos(h) + ALONG_TRACK_M * math.sin(h), h + HEADING_ERROR_RAD)


def make_status(pb, t0, start):
    t = time.time() - t0
    rx, ry, ra = reference_at(t)
    ex, ey, ea = estimate_at(t)
    s = pb.Status()
    s.daemon_time_s = time.monotonic() - start
    s.mode = pb.MODE_RUN
    s.reason = "start gate passed"
    s.mission_id = MISSION_ID
    s.progress.trajectory_time_s = t
    s.progress.duration_s = 600.0
    s.progress.distance_done_m = RADIUS_M * OMEGA_RAD_S * t
    s.progress.distance_left_m = RADIUS_M * OMEGA_RAD_S * (600.0 - t)
    s.progress.eta_s = 600.0 - t
    s.estimate.x_m, s.estimate.y_m, s.estimate.alpha_rad = ex, ey, ea
    s.covariance.extend([1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-5])
    s.reference.x_m, s.reference.y_m, s.reference.alpha_rad = rx, ry, ra
    s.error.cross_track_m = CROSS_TRACK_M
    s.error.along_track_m = ALONG_TRACK_M
    s.error.heading_rad = HEADING_ERROR_RAD
    w = s.wheels
    w.command_right_rad_s, w.command_left_rad_s = COMMAND_RIGHT_RAD_S, COMMAND_LEFT_RAD_S
    w.measured_right_rad_s, w.measured_left_rad_s = COMMAND_RIGHT_RAD_S - 0.02, COMMAND_LEFT_RAD_S + 0.02
    w.u_min_right_rad_s = w.u_min_left_rad_s = U_MIN_RAD_S
    w.u_max_right_rad_s = w.u_max_left_rad_s = U_MAX_RAD_S
    for k in range(1, 21):  # the planned horizon: the reference ahead, 0.1 s apart
        px, py, pa = reference_at(t + 0.1 * k)
        p = s.plan.add()
        p.x_m, p.y_m, p.alpha_rad = px, py, pa
    s.timing.cycles = int(1000 * s.daemon_time_s)
    s.timing.overruns = int(s.daemon_time_s // 5)
    s.timing.cycle_p99_us = CYCLE_P99_US
    s.timing.cycle_max_us = 900.0
    s.gate.holding = False
    s.estimator.has_pose = True
    s.estimator.fixes_used = int(20 * s.daemon_time_s)
    s.lease.held = True
    s.lease.holder = LEASE_HOLDER
    s.lease.expires_in_s = 1.5
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--proto-out", required=True)
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--t0", type=float, default=None)
    ap.add_argument("--tls-cert", default="", help="PEM certificate: serve TLS (with --tls-key)")
    ap.add_argument("--tls-key", default="")
    args = ap.parse_args()
    import grpc
    pb = proto_module(args.source_dir, args.proto_out)
    t0 = time.time() if args.t0 is None else args.t0
    start = time.monotonic()
    stopping = threading.Event()

    def watch(request, context):
        if not 1.0 <= request.rate_hz <= 50.0:
            context.abort(grpc.StatusCode.INVALID_ARGUMENT, "rate_hz must be in [1, 50]")
        period = 1.0 / request.rate_hz
        while context.is_active() and not stopping.is_set():
            yield make_status(pb, t0, start)
            time.sleep(period)

    def get_status(request, context):
        return make_status(pb, t0, start)

    ser = lambda m: m.SerializeToString()  # noqa: E731
    handler = grpc.method_handlers_generic_handler("skid.operator.v1.Operator", {
        "Watch": grpc.unary_stream_rpc_method_handler(
            watch, request_deserializer=pb.WatchRequest.FromString, response_serializer=ser),
        "GetStatus": grpc.unary_unary_rpc_method_handler(
            get_status, request_deserializer=pb.StatusRequest.FromString, response_serializer=ser),
    })
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=16))
    server.add_generic_rpc_handlers((handler,))
    if args.tls_cert:
        with open(args.tls_cert, "rb") as c, open(args.tls_key, "rb") as k:
            credentials = grpc.ssl_server_credentials([(k.read(), c.read())])
        port = server.add_secure_port(f"127.0.0.1:{args.port}", credentials)
    else:
        port = server.add_insecure_port(f"127.0.0.1:{args.port}")
    if port == 0:
        print(f"cannot bind 127.0.0.1:{args.port}", file=sys.stderr)
        return 71
    server.start()
    print(f"port {port}", flush=True)
    done = threading.Event()

    def on_term(*_):
        stopping.set()
        server.stop(0)
        done.set()
    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, on_term)
    done.wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
