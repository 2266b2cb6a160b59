#!/usr/bin/python3
"""skid-view's Foxglove port with a client that is not ours (docs/view.md, "Tests"): npm's
@foxglove/ws-protocol and ws, installed at test time into a temporary folder, against skid-view
fed by the fake daemon. Asserts the advertised channels and their schema names, at least N
/skid/status messages whose values are what the fake sent, poses on the circle, a status
message for an unknown op and for an unknown channel (the connection stays open), and that an
unsubscribed channel stops.

    view_foxglove_test.py SKID_VIEW SOURCE_DIR      (exit 77: node / npm missing or the registry unreachable)"""
import json
import math
import os
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fake_watch_daemon as fake  # noqa: E402
from view_common import Checks, require_grpc, HERE, Processes, skip  # noqa: E402

N = 20


def main():
    view_exe, source_dir = sys.argv[1:3]
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        skip("node or npm is not installed")
    require_grpc()
    c = Checks()
    procs = Processes(view_exe, source_dir)
    modules = os.path.join(procs.tmp, "npm")
    try:
        r = subprocess.run([npm, "install", "--prefix", modules, "--no-audit", "--no-fund", "--loglevel=error",
                            "@foxglove/ws-protocol", "ws"], capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired:
        skip("npm install @foxglove/ws-protocol ws took over 240 s (registry unreachable?)")
    if r.returncode != 0:
        skip(f"npm install @foxglove/ws-protocol ws failed (registry unreachable?): {r.stderr.strip()[-300:]}")
    try:
        procs.start_fake()
        _, fox_url = procs.start_view()
        c.check(procs.wait_connected(), "skid-view has the fake daemon's Watch stream")
        env = dict(os.environ, NODE_PATH=os.path.join(modules, "node_modules"))
        p = subprocess.run([node, os.path.join(HERE, "foxglove_client.js"), fox_url, str(N)],
                           capture_output=True, text=True, timeout=60, env=env)
        c.check(p.returncode == 0, f"the client ran ({p.returncode}; {p.stderr.strip()[-300:]})")
        seen = json.loads(p.stdout.strip().splitlines()[-1])
        c.check(not seen["errors"], f"no client errors ({seen['errors']})")
        c.check((seen["serverInfo"] or {}).get("name") == "skid-view", f"serverInfo from skid-view ({seen['serverInfo']})")
        schemas = {ch["topic"]: ch["schemaName"] for ch in seen["channels"]}
        want = {"/skid/pose": "foxglove.PoseInFrame", "/skid/reference": "foxglove.PoseInFrame",
                "/skid/plan": "foxglove.PosesInFrame", "/skid/footprint": "foxglove.SceneUpdate",
                "/skid/status": "skid.view.Status"}
        c.check(schemas == want, f"the advertised channels and schema names ({schemas})")
        c.check(all(ch["encoding"] == "json" and json.loads(ch["schema"])["type"] == "object" for ch in seen["channels"]),
                "every channel JSON-encoded with a JSON Schema")
        st = seen["status"]
        c.check(len(st) >= N, f"at least {N} /skid/status messages ({len(st)})")
        bad = [m["value"] for m in st if not (
            m["value"]["mode"] == "RUN" and m["value"]["mission_id"] == fake.MISSION_ID
            and abs(m["value"]["cross_track_m"] - fake.CROSS_TRACK_M) < 1e-9
            and abs(m["value"]["along_track_m"] - fake.ALONG_TRACK_M) < 1e-9
            and abs(m["value"]["command_right_rad_s"] - fake.COMMAND_RIGHT_RAD_S) < 1e-9
            and abs(m["value"]["u_max_left_rad_s"] - fake.U_MAX_RAD_S) < 1e-9
            and abs(m["value"]["cycle_p99_us"] - fake.CYCLE_P99_US) < 1e-9 and m["value"]["connected"])]
        c.check(not bad, f"every /skid/status message carries what the fake sent ({len(bad)} not; {bad[:1]})")
        now_ns = time.time() * 1e9
        stamps = [int(m["timestamp_ns"]) for m in st]
        c.check(all(now_ns - 60e9 < t <= now_ns for t in stamps) and stamps == sorted(stamps),
                "message timestamps: Unix time in ns, in order")
        radius_m = math.hypot(fake.RADIUS_M - fake.CROSS_TRACK_M, fake.ALONG_TRACK_M)
        poses = [m["value"]["pose"]["position"] for m in seen["pose"]]
        c.check(poses and all(abs(math.hypot(p["x"], p["y"]) - radius_m) < 1e-6 for p in poses),
                f"/skid/pose on the estimate's circle ({len(poses)} poses)")
        levels = [s.get("level") for s in seen["statuses"]]
        c.check(len(levels) >= 2 and all(lv == 2 for lv in levels[:2]),
                f"an unknown op and an unknown channel each answered with an error status ({seen['statuses']})")
        c.check(seen["afterUnsubscribe"] <= 1, f"/skid/status stops after unsubscribe ({seen['afterUnsubscribe']} after)")
        c.check(seen["poseAfterUnsubscribe"] >= 5, f"/skid/pose goes on ({seen['poseAfterUnsubscribe']} after)")
        c.check(procs.view.poll() is None, "skid-view still runs")
    finally:
        rc = procs.stop()
        shutil.rmtree(modules, ignore_errors=True)
    c.check(rc == 0, f"skid-view exits 0 on SIGTERM ({rc})")
    c.exit()


if __name__ == "__main__":
    main()
