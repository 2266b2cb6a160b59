#!/usr/bin/python3
"""skid-view on the real daemon (docs/view.md, "Tests"): skid-nmpcd and skid-sim as processes on
127.0.0.1 (the e2e suite's Run: the start-up mission starts by itself, the operator interface on
a free port), skid-view at 50 Hz on the daemon's Watch stream, and clients that are not ours.
Beside them the test keeps its own Watch stream at 50 Hz (Debian's python3-grpcio), every status
stamped with time.time() on receipt: what the daemon reported, and when.

    view_e2e.py browser --source-dir DIR --build-dir DIR
        Debian's chromium through python3-selenium: #mode, #mission, #cross-track and
        #along-track match the test's Watch stream within a tolerance; the map's screenshot has
        the path colour where the daemon's reference points were (kept in BUILD/artifacts/);
        Pause and Resume through the operator interface, and every change of mode on the page
        (a MutationObserver on #mode, Date.now()) within 100 ms of the test's Watch stream
        reporting it.
    view_e2e.py clients --source-dir DIR --build-dir DIR
        a page client and a Foxglove client that connect and never read: the test's Watch stream
        and a reading page client keep the Watch rate, and the stuck ones lose old frames instead
        of queueing them; then npm's @foxglove/ws-protocol (tests/view/foxglove_client.js) gets
        /skid/status with the daemon's values (skipped when node / npm is missing).

Exit 0 pass, 1 fail, 77 skipped (a tool missing: chromium, its driver, selenium; node, npm or
the npm registry)."""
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
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "view"))
import e2e  # noqa: E402
from e2e import Run, check  # noqa: E402
from operator_e2e import Client, proto_module  # noqa: E402
import view_common  # noqa: E402
from view_common import Processes, wait_for  # noqa: E402

RATE_HZ = 50.0  # skid-view's and the test's Watch rate (the most the daemon serves)
MODE_LATENCY_MAX_S = 0.100  # docs/view.md, "Tests": the page shows a change of mode within this


def mode_text(pb, st):
    """What the page shows in #mode for a status (view.js showFields)."""
    name = pb.Mode.Name(st.mode)
    return (name[5:] if name.startswith("MODE_") else name) + (" (paused)" if st.paused else "")


class WatchRecorder:
    """The test's own Watch stream on a thread: (time.time() at receipt, Status) for each."""

    def __init__(self, pb, address, rate_hz=RATE_HZ):
        import grpc
        self.pb, self.rows, self.error = pb, [], None
        self.channel = grpc.insecure_channel(address)
        watch = self.channel.unary_stream("/skid.operator.v1.Operator/Watch",
                                          request_serializer=lambda m: m.SerializeToString(),
                                          response_deserializer=pb.Status.FromString)
        self.call = watch(pb.WatchRequest(rate_hz=rate_hz))
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        try:
            for st in self.call:
                self.rows.append((time.time(), st))
        except Exception as e:  # cancelled at the end, or the daemon went away
            self.error = e

    def since(self, t):
        return [(ts, st) for ts, st in list(self.rows) if ts >= t]

    def latest(self):
        return self.rows[-1] if self.rows else (0.0, None)

    def wait(self, pred, timeout_s):
        return wait_for(lambda: self.rows and pred(self.rows[-1][1]), timeout_s, step_s=0.01)

    def gaps_s(self, t0, t1):
        """The longest time between two statuses received in [t0, t1], and how many there were."""
        ts = [t for t, _ in list(self.rows) if t0 <= t <= t1]
        return (max((b - a for a, b in zip(ts, ts[1:])), default=math.inf), len(ts))

    def close(self):
        self.call.cancel()
        self.thread.join(timeout=5)
        self.channel.close()


class Setup:
    """Simulator, daemon (operator interface on a free port), skid-view at RATE_HZ and the
    test's Watch stream; close() stops every process started, by its pid."""

    def __init__(self, args, name):
        self.run = Run(args, name)
        self.pb = proto_module(args.source_dir, tempfile.mkdtemp(prefix="skid-view-pb-", dir=self.run.dir))
        self.view = Processes(os.path.join(args.build_dir, "bin/skid-view"), args.source_dir)
        self.watch = None
        try:
            self._start()
        except BaseException:  # nothing left running when the start fails
            self.run.dump()
            self.close(False)
            raise

    def _start(self):
        self.sim = self.run.start_sim()
        self.daemon = self.run.start_daemon()
        check(self.run.wait_log(self.daemon, "operator interface on", 20), "the daemon's operator interface listens")
        m = re.search(r"operator interface on \S+ \(port (\d+)", self.run.log(self.daemon))
        self.view.daemon_port = int(m.group(1))
        self.address = f"127.0.0.1:{self.view.daemon_port}"
        self.client = Client(self.pb, self.address)
        self.watch = WatchRecorder(self.pb, self.address)
        self.page_url, self.foxglove_url = self.view.start_view("--rate-hz", f"{RATE_HZ:g}")
        check(self.view.wait_connected(15), "skid-view has the daemon's Watch stream")
        run_mode = self.pb.Mode.Value("MODE_RUN")
        check(self.watch.wait(lambda st: st.mode == run_mode, 20), "the daemon runs the start-up mission (RUN)")

    def close(self, ok):
        """Stops everything; on success also checks that skid-view, the daemon and the
        simulator exit 0 (the daemon's summary holds the e2e suite's hazard checks, e2e.load)."""
        if self.watch:
            self.watch.close()
        rc_view = self.view.stop()
        if ok:
            check(rc_view == 0, f"skid-view exits 0 on SIGTERM ({rc_view})")
            check(self.run.stop(self.daemon) == 0, "the daemon exits 0")
            check(self.run.stop(self.sim) == 0, "the simulator exits 0")
            e2e.load(self.run.daemon_json)
        self.run.cleanup()


def near_in_time(rows, t, before_s, after_s):
    return [st for ts, st in rows if t - before_s <= ts <= t + after_s]


def check_fields(s, driver, samples=5):
    """#mode, #mission, #cross-track and #along-track, read with Date.now() in one script, against
    the statuses the test's stream received around then: the page shows a status of the last
    0.5 s of the daemon's (skid-view's stream is another one, at the same rate), to the 3
    decimals it prints."""
    pb = s.pb
    for k in range(samples):
        page = driver.execute_script(
            "const t = (id) => document.getElementById(id).textContent;"
            "return {now_ms: Date.now(), mode: t('mode'), mission: t('mission'),"
            " cross: t('cross-track'), along: t('along-track')};")
        now = page["now_ms"] / 1000.0
        time.sleep(0.15)  # the statuses just after now_ms have arrived too
        near = near_in_time(s.watch.rows, now, 0.5, 0.05)
        check(near, f"sample {k}: the test's stream has statuses around the page's reading ({len(near)})")
        modes = {mode_text(pb, st) for st in near}
        missions = {st.mission_id or "(none)" for st in near}
        check(page["mode"] in modes, f"sample {k}: #mode {page['mode']!r} is the daemon's ({sorted(modes)})")
        check(page["mission"] in missions and page["mission"] != "(none)",
              f"sample {k}: #mission {page['mission']!r} is the daemon's ({sorted(missions)})")
        for field, key in (("cross", "cross_track_m"), ("along", "along_track_m")):
            text = page[field]
            check(text.endswith(" m"), f"sample {k}: #{field}-track {text!r} in m")
            shown = float(text.split()[0])
            off = min(abs(shown - getattr(st.error, key)) for st in near)
            check(off <= 0.0015, f"sample {k}: #{field}-track {shown:.3f} m within 1.5 mm of the daemon's "
                                 f"{key} around then ({off * 1000:.2f} mm)")
        time.sleep(0.35)


def check_map(s, driver, artifact):
    """A screenshot of the map (frozen, so that it and worldToPixel map alike): the path colour
    near the reference points the test's stream received 1 to 4 s ago, none 2 m to the side of
    them where no reference point has been."""
    from view_browser_test import PATH_RGB, near_colour, png_pixels
    from selenium.webdriver.common.by import By
    rows = list(s.watch.rows)
    t_now = rows[-1][0]
    refs = [(st.reference.x_m, st.reference.y_m, st.reference.alpha_rad) for _, st in rows if st.mission_id]
    samples = [st for ts, st in rows[::10] if t_now - 4.0 <= ts <= t_now - 1.0 and st.mission_id]
    driver.find_element(By.ID, "freeze").click()
    time.sleep(0.3)
    shot = driver.find_element(By.ID, "map").screenshot_as_png
    os.makedirs(os.path.dirname(artifact), exist_ok=True)
    with open(artifact, "wb") as f:
        f.write(shot)
    print(f"  the map's screenshot: {artifact}")
    border = driver.execute_script("return document.getElementById('map').clientLeft;")
    to_px = lambda pts: [(px + border, py + border) for px, py in driver.execute_script(  # noqa: E731
        "return arguments[0].map(p => window.skidView.worldToPixel(p[0], p[1]));", pts)]
    w, h, img = png_pixels(shot)
    on = [(st.reference.x_m, st.reference.y_m) for st in samples]
    check(len(on) >= 10, f"reference points 1 to 4 s old to look for ({len(on)})")
    inside = [p for p in to_px(on) if 5 <= p[0] < w - 5 and 5 <= p[1] < h - 5]
    check(len(inside) == len(on), f"they lie on the map ({len(inside)} of {len(on)})")
    hits = sum(near_colour(img, px, py, PATH_RGB) for px, py in inside)
    check(hits >= 0.85 * len(on), f"the path colour where the daemon's reference was ({hits} of {len(on)})")
    side = []
    for st in samples:
        a = st.reference.alpha_rad
        q = (st.reference.x_m - 2.0 * math.sin(a), st.reference.y_m + 2.0 * math.cos(a))
        if min(math.hypot(q[0] - x, q[1] - y) for x, y, _ in refs) > 1.0:
            side.append(q)
    check(side, f"points 2 m to the side of the path, 1 m from any reference point ({len(side)})")
    off = sum(near_colour(img, px, py, PATH_RGB) for px, py in to_px(side))
    check(off == 0, f"no path colour 2 m to the side of the path ({off} of {len(side)})")
    driver.find_element(By.ID, "freeze").click()


OBSERVER_JS = """
window.skidModeLog = [];
const el = document.getElementById('mode');
new MutationObserver(() => {
  const entry = {text: el.textContent, dom_ms: Date.now(), paint_ms: null};
  window.skidModeLog.push(entry);
  requestAnimationFrame(() => { entry.paint_ms = Date.now(); });
}).observe(el, {childList: true, characterData: true, subtree: true});
return el.textContent;
"""


def mode_latency(s, driver, cycles=2):
    """Pause and Resume `cycles` times through the operator interface (one-shot calls, nobody
    holds the lease); every change of #mode's text in the test's stream, matched with the page's
    first change to that text. Returns the latencies in s (page's DOM minus the test's receipt)."""
    pb = s.pb
    M = pb.Mode
    start_text = driver.execute_script(OBSERVER_JS)
    t0 = time.time()
    for k in range(cycles):
        s.client.command("Pause")
        check(s.watch.wait(lambda st: st.mode == M.Value("MODE_STOP") and st.paused, 10),
              f"Pause {k + 1}: STOP, paused")
        time.sleep(0.5)
        s.client.command("Resume")
        check(s.watch.wait(lambda st: st.mode == M.Value("MODE_RUN") and not st.paused, 10),
              f"Resume {k + 1}: RUN")
        time.sleep(1.0)
    time.sleep(0.3)  # the page's last change has arrived
    # The test's stream: each change of the text, with how long that text then held.
    changes, prev = [], start_text
    for ts, st in s.watch.since(t0):
        text = mode_text(pb, st)
        if text != prev:
            changes.append([ts, text, None])
            prev = text
    for a, b in zip(changes, changes[1:]):
        a[2] = b[0] - a[0]
    page = driver.execute_script("return window.skidModeLog;")
    print("  the test's Watch stream:", [(round(ts - t0, 3), text) for ts, text, _ in changes])
    print("  the page's #mode:", [(round(e["dom_ms"] / 1000 - t0, 3), e["text"]) for e in page])
    latencies, paints, used = [], [], set()
    for ts, text, held_s in changes:
        match = next((i for i, e in enumerate(page) if i not in used and e["text"] == text
                      and ts - 1.0 <= e["dom_ms"] / 1000 <= ts + 2.0), None)
        if match is None:
            # skid-view's stream samples the daemon at the same rate as the test's, so a mode
            # held for less than two periods may fall between its samples.
            check(held_s is not None and held_s < 2.0 / RATE_HZ,
                  f"#mode shows {text!r} (held {held_s} s in the daemon's stream)")
            continue
        used.add(match)
        latencies.append(page[match]["dom_ms"] / 1000 - ts)
        if page[match]["paint_ms"] is not None:
            paints.append(page[match]["paint_ms"] / 1000 - ts)
    check(len(latencies) >= 3 * cycles, f"at least {3 * cycles} changes of mode measured ({len(latencies)})")
    ms = lambda xs: ", ".join(f"{x * 1000:.0f}" for x in xs)  # noqa: E731
    print(f"  mode change latency, page DOM - test's Watch receipt [ms]: {ms(latencies)}")
    print(f"  the same to the next animation frame after the DOM change [ms]: {ms(paints)}")
    check(max(latencies) <= MODE_LATENCY_MAX_S,
          f"the page shows every change of mode within {MODE_LATENCY_MAX_S * 1000:.0f} ms of the "
          f"daemon's Watch stream (max {max(latencies) * 1000:.0f} ms, median "
          f"{sorted(latencies)[len(latencies) // 2] * 1000:.0f} ms)")
    return latencies


def scenario_browser(args):
    view_common.require_browser()
    from selenium.webdriver.common.by import By
    s = Setup(args, "view-browser")
    driver, ok = None, False
    try:
        driver = view_common.start_browser(os.path.join(s.view.tmp, "chromium"))  # removed at the end
        driver.get(s.page_url)
        text = lambda id_: driver.find_element(By.ID, id_).text  # noqa: E731
        check(wait_for(lambda: text("mode") == "RUN", 15), f"#mode shows RUN ({text('mode')!r})")
        check(text("link") == "", "no unreachable notice")
        check_fields(s, driver)
        time.sleep(max(0.0, 5.0 - (time.time() - s.watch.rows[0][0])))  # a trail of 4 s at least
        check_map(s, driver, os.path.join(args.build_dir, "artifacts", "e2e_view_browser_map.png"))
        mode_latency(s, driver)
        check_fields(s, driver, samples=2)
        logs = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        check(not logs, f"no errors in the browser's console ({logs[:3]})")
        check(s.watch.error is None, f"the test's Watch stream ran throughout ({s.watch.error})")
        ok = True
    except Exception:
        s.run.dump()
        raise
    finally:
        if driver is not None:
            driver.quit()
        s.close(ok)


def npm_install(dest):
    """npm install of @foxglove/ws-protocol and ws into dest, started now (it runs while the
    daemon starts); None when node or npm is missing."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if not node or not npm:
        return None
    p = subprocess.Popen([npm, "install", "--prefix", dest, "--no-audit", "--no-fund", "--loglevel=error",
                          "@foxglove/ws-protocol", "ws"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.started = time.monotonic()
    return p


NPM_TIMEOUT_S = 60.0


STUCK_S = 6.0


def check_stuck_clients(s):
    """A page client and a Foxglove client (subscribed to every channel) that connect and never
    read, with a 4 KiB receive buffer, for STUCK_S: a reading page client and the test's own
    Watch stream keep the Watch rate all that time, and each stuck client, read at last, finds
    a jump in the time of its frames (its queue dropped old frames instead of keeping them)."""
    from view_http_test import WsClient, host_port
    page, fox = host_port(s.page_url), host_port(s.foxglove_url)
    stuck = WsClient(page, rcvbuf=4096)
    stuck_fox = WsClient(fox, "/", protocol="foxglove.websocket.v1", rcvbuf=4096)
    check(stuck.status.endswith("101 Switching Protocols") and stuck_fox.status.endswith("101 Switching Protocols"),
          f"the stuck clients connect ({stuck.status}; {stuck_fox.status})")
    stuck_fox.send_text(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": i, "channelId": i + 1} for i in range(5)]}).encode())
    good = WsClient(page)
    t0 = time.time()
    n_status, last_daemon_s, good_gap_s = 0, None, 0.0
    while time.time() < t0 + STUCK_S:
        op, data = good.frame()
        m = json.loads(data) if op == 1 else {}
        if m.get("type") == "status":
            n_status += 1
            d = m["status"]["daemon_time_s"]
            if last_daemon_s is not None:
                good_gap_s = max(good_gap_s, d - last_daemon_s)
            last_daemon_s = d
    t1 = time.time()
    want = 0.8 * RATE_HZ * (t1 - t0)
    check(n_status >= want and good_gap_s < 0.25,
          f"a reading page client beside the stuck ones: {n_status} statuses in {t1 - t0:.1f} s "
          f"(>= {want:.0f}), the daemon's time never jumps more than 0.25 s ({good_gap_s:.3f} s)")
    gap_s, n = s.watch.gaps_s(t0, t1)
    check(n >= want and gap_s < 0.25,
          f"the test's Watch stream meanwhile: {n} statuses, longest gap {gap_s * 1000:.0f} ms (< 250 ms)")
    check(s.view.view.poll() is None, "skid-view runs")
    # The stuck clients read now, until they have caught up: what skid-view and the kernel kept
    # for them while they were stuck. The page's statuses carry the daemon's time; Foxglove's
    # message data skid-view's receive time (opcode 1, subscription u32, timestamp u64 ns).
    def page_time(op, data):
        m = json.loads(data) if op == 1 else {}
        return m["status"]["daemon_time_s"] if m.get("type") == "status" else None

    def foxglove_time(op, data):
        return struct.unpack("<Q", data[5:13])[0] / 1e9 if op == 2 and data[:1] == b"\x01" else None
    daemon_now = lambda: s.watch.latest()[1].daemon_time_s  # noqa: E731
    for name, client, stamp, t_stall, latest in (
            ("page", stuck, page_time, s.watch.since(t0)[0][1].daemon_time_s, daemon_now),
            ("Foxglove", stuck_fox, foxglove_time, t0, time.time)):
        client.s.settimeout(1.0)
        times = []
        try:
            while len(times) < 2000 and not (times and times[-1] >= latest() - 0.2):
                t = stamp(*client.frame())
                if t is not None:
                    times.append(t)
        except (OSError, ConnectionError):
            pass
        steps = [b - a for a, b in zip(times, times[1:])]
        jump = max(steps, default=0.0)
        kept_s = times[steps.index(jump)] - t_stall if steps else math.nan
        check(jump > 0.5 * STUCK_S,
              f"the stuck {name} client lost old frames, not the fresh ones: its frames jump {jump:.2f} s "
              f"(> {0.5 * STUCK_S:.1f} s; {len(times)} read, those before the jump {kept_s:.2f} s of the stall)")
    for w in (stuck, stuck_fox, good):
        w.close()


def check_foxglove(s, npm, modules, count=50):
    """npm's @foxglove/ws-protocol against skid-view on the daemon: `count` /skid/status messages,
    each with the mode, mission and errors of the test's stream's statuses around the same
    daemon time, at the Watch rate; poses at the daemon's estimate."""
    try:  # started with the scenario: 60 s in all, well inside the test's TIMEOUT
        out, err = npm.communicate(timeout=max(1.0, NPM_TIMEOUT_S - (time.monotonic() - npm.started)))
    except subprocess.TimeoutExpired:
        return f"npm install @foxglove/ws-protocol ws took over {NPM_TIMEOUT_S:.0f} s (registry unreachable?)"
    if npm.returncode != 0:
        return f"npm install @foxglove/ws-protocol ws failed (registry unreachable?): {err.strip()[-300:]}"
    env = dict(os.environ, NODE_PATH=os.path.join(modules, "node_modules"))
    p = subprocess.run([shutil.which("node"), os.path.join(HERE, "..", "view", "foxglove_client.js"),
                        s.foxglove_url, str(count)], capture_output=True, text=True, timeout=60, env=env)
    check(p.returncode == 0, f"the Foxglove client ran ({p.returncode}; {p.stderr.strip()[-300:]})")
    time.sleep(0.1)
    seen = json.loads(p.stdout.strip().splitlines()[-1])
    check(not seen["errors"], f"no client errors ({seen['errors']})")
    st = seen["status"]
    check(len(st) >= count, f"{count} /skid/status messages ({len(st)})")
    rows = list(s.watch.rows)
    by_time = sorted((r.daemon_time_s, r) for _, r in rows)
    bad = []
    for m in st:
        v = m["value"]
        # The daemon's statuses just before and after this one's daemon time (the two streams
        # sample the same published snapshots at their own phases): the values lie between.
        lo = [r for d, r in by_time if v["daemon_time_s"] - 0.05 <= d <= v["daemon_time_s"]][-1:]
        hi = [r for d, r in by_time if v["daemon_time_s"] <= d <= v["daemon_time_s"] + 0.05][:1]
        pair = lo + hi

        def between(get, value):
            return min(get(r) for r in pair) - 0.0005 <= value <= max(get(r) for r in pair) + 0.0005
        if not (v["connected"] and lo and hi and v["mode"] in {mode_text(s.pb, r).split()[0] for r in pair}
                and v["mission_id"] in {r.mission_id for r in pair}
                and between(lambda r: r.error.cross_track_m, v["cross_track_m"])
                and between(lambda r: r.error.along_track_m, v["along_track_m"])):
            bad.append((v["daemon_time_s"], v["mode"], v["mission_id"], v["cross_track_m"],
                        [(r.daemon_time_s, r.error.cross_track_m) for r in pair]))
    check(not bad, f"every /skid/status message has the mode, mission and errors of the daemon's statuses "
                   f"around its daemon time (within 0.5 mm; {len(bad)} not: {bad[:2]})")
    stamps = [int(m["timestamp_ns"]) / 1e9 for m in st]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if stamps[-1] > stamps[0] else 0.0
    check(rate >= 0.8 * RATE_HZ, f"/skid/status at the Watch rate ({rate:.1f} Hz, >= {0.8 * RATE_HZ:.0f})")
    est = [(ts, r.estimate.x_m, r.estimate.y_m) for ts, r in rows]
    far = 0
    for m in seen["pose"]:
        t, p = int(m["timestamp_ns"]) / 1e9, m["value"]["pose"]["position"]
        near = [math.hypot(x - p["x"], y - p["y"]) for ts, x, y in est if abs(ts - t) <= 0.3]
        far += not near or min(near) > 0.02
    check(seen["pose"] and far == 0, f"/skid/pose at the daemon's estimate (2 cm; {far} of {len(seen['pose'])} not)")
    return None


def scenario_clients(args):
    modules = tempfile.mkdtemp(prefix="skid-view-npm-")
    npm = npm_install(modules)
    s, ok, why = None, False, None
    try:
        s = Setup(args, "view-clients")
        check_stuck_clients(s)
        why = "node or npm is not installed" if npm is None else check_foxglove(s, npm, modules)
        check(s.watch.error is None, f"the test's Watch stream ran throughout ({s.watch.error})")
        ok = True
    except Exception:
        if s is not None:
            s.run.dump()
        raise
    finally:
        if npm is not None and npm.poll() is None:
            npm.kill()
            npm.wait()
        shutil.rmtree(modules, ignore_errors=True)
        if s is not None:
            s.close(ok)
    if why:
        raise e2e.Skip(f"the stuck-client checks passed; the Foxglove client did not run: {why}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", choices=["browser", "clients"])
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--build-dir", required=True)
    args = ap.parse_args()
    scenario = {"browser": scenario_browser, "clients": scenario_clients}[args.scenario]
    return e2e.run_scenario(f"view {args.scenario}", scenario, args)


if __name__ == "__main__":
    sys.exit(main())
