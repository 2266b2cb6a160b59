#!/usr/bin/python3
"""skid-view's page in a browser that is not ours (docs/view.md, "Tests"): Debian's chromium,
headless, driven by python3-selenium through chromium-driver, against skid-view fed by the fake
daemon (fake_watch_daemon.py: a platform on a circle with a known error).

Asserts that #mode, #mission and #cross-track show what the fake sent, that the map draws the
reference where the page's own mapping (window.skidView.worldToPixel) puts the circle (pixels
of the path colour in a screenshot), that the page loads nothing from elsewhere, that a killed
daemon shows "daemon unreachable since ..." and that a restarted one is shown again, and that
the page reconnects to a restarted skid-view.

    view_browser_test.py SKID_VIEW SOURCE_DIR      (exit 77: chromium, its driver or selenium missing)"""
import math
import os
import struct
import sys
import time
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fake_watch_daemon as fake  # noqa: E402
from view_common import Checks, require_browser, require_grpc, Processes, start_browser, wait_for  # noqa: E402

PATH_RGB = (0, 80, 255)  # COLORS.reference of view.js


def png_pixels(data):
    """(width, height, rows of (r, g, b)) of an 8-bit RGB or RGBA PNG (what chromium writes)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, width = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        pos += 12 + n
        if kind == b"IHDR":
            width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and ctype in (2, 6) and interlace == 0, (depth, ctype, interlace)
            bpp = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev, i = [], bytearray(stride), 0
    for _ in range(height):
        f, line = raw[i], bytearray(raw[i + 1:i + 1 + stride])
        i += 1 + stride
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 0xFF
            elif f == 2:
                line[x] = (line[x] + b) & 0xFF
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 0xFF
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 0xFF
        rows.append([tuple(line[k:k + 3]) for k in range(0, stride, bpp)])
        prev = line
    return width, height, rows


def near_colour(rows, px, py, rgb, radius=3, tol=60):
    h, w = len(rows), len(rows[0])
    for y in range(int(round(py)) - radius, int(round(py)) + radius + 1):
        for x in range(int(round(px)) - radius, int(round(px)) + radius + 1):
            if 0 <= x < w and 0 <= y < h and all(abs(rows[y][x][k] - rgb[k]) <= tol for k in range(3)):
                return True
    return False


def main():
    view_exe, source_dir = sys.argv[1:3]
    require_browser()
    from selenium.webdriver.common.by import By
    require_grpc()
    c = Checks()
    procs = Processes(view_exe, source_dir)
    driver = None
    try:
        procs.start_fake()
        page_url, _ = procs.start_view()
        c.check(procs.wait_connected(), "skid-view has the fake daemon's Watch stream")
        driver = start_browser(f"{procs.tmp}/chromium")
        driver.get(page_url)
        text = lambda id_: driver.find_element(By.ID, id_).text  # noqa: E731

        c.check(wait_for(lambda: text("mode") == "RUN", 15), f"#mode shows RUN ({text('mode')!r})")
        c.check(text("mission") == fake.MISSION_ID, f"#mission shows {fake.MISSION_ID} ({text('mission')!r})")
        cross = text("cross-track")
        c.check(cross.endswith(" m") and abs(float(cross.split()[0]) - fake.CROSS_TRACK_M) < 0.002,
                f"#cross-track shows {fake.CROSS_TRACK_M} m ({cross!r})")
        along = text("along-track")
        c.check(abs(float(along.split()[0]) - fake.ALONG_TRACK_M) < 0.002, f"#along-track ({along!r})")
        c.check(fake.LEASE_HOLDER in text("lease"), f"#lease names the holder ({text('lease')!r})")
        c.check(text("gate") == "open", f"#gate ({text('gate')!r})")
        c.check(text("cycle-p99").startswith("420 µs"), f"#cycle-p99 ({text('cycle-p99')!r})")
        c.check(text("link") == "" and not driver.find_element(By.ID, "link").is_displayed(),
                "no unreachable notice while connected")

        # The map: let the trail grow, then compare a screenshot with the circle as the page maps it.
        time.sleep(6.0)
        # The view follows the platform: held still (the page's freeze button) so that the
        # screenshot and worldToPixel map alike.
        now = time.time() - procs.t0
        driver.find_element(By.ID, "freeze").click()
        time.sleep(0.3)
        shot = driver.find_element(By.ID, "map").screenshot_as_png
        with open(os.path.join(procs.tmp, "map.png"), "wb") as f:
            f.write(shot)
        border = driver.execute_script("return document.getElementById('map').clientLeft;")
        # Reference points 2.5 to 5.5 s old: drawn, and clear of the footprint at the estimate.
        samples = [now - 2.5 - 0.25 * k for k in range(13)]
        # The screenshot includes the canvas's border: worldToPixel is inside it.
        pixels = [(px + border, py + border) for px, py in driver.execute_script(
            "return arguments[0].map(p => window.skidView.worldToPixel(p[0], p[1]));",
            [list(fake.reference_at(t)[:2]) for t in samples])]
        w, h, rows = png_pixels(shot)
        c.check((w, h) == (800 + 2 * border, 560 + 2 * border), f"the map's screenshot is 800 x 560 px inside its border ({w} x {h})")
        inside = [(px, py) for px, py in pixels if 5 <= px < w - 5 and 5 <= py < h - 5]
        c.check(len(inside) == len(samples), f"the sampled reference points lie on the map ({len(inside)} of {len(samples)})")
        hits = sum(near_colour(rows, px, py, PATH_RGB) for px, py in inside)
        c.check(hits >= 0.85 * len(samples), f"the path colour where the reference was ({hits} of {len(samples)} points)")
        centre = [v + border for v in driver.execute_script("return window.skidView.worldToPixel(0, 0);")]
        c.check(not near_colour(rows, centre[0], centre[1], PATH_RGB, radius=6),
                f"no path colour at the circle's centre {centre}")
        est = driver.execute_script("return window.skidView.worldToPixel(arguments[0], arguments[1]);",
                                    *fake.estimate_at(now)[:2])
        est = [v + border for v in est]
        c.check(abs(est[0] - w / 2) < 30 and abs(est[1] - h / 2) < 30,
                f"the view follows the platform (estimate at {est}, centre {w / 2}, {h / 2})")
        driver.find_element(By.ID, "freeze").click()
        c.check(wait_for(lambda: not driver.execute_script("return window.skidView.state.frozen;"), 2),
                "the map follows again")
        foreign = driver.execute_script(
            "return performance.getEntriesByType('resource').map(e => e.name)"
            ".filter(n => !n.startsWith(location.origin) && !n.startsWith('ws://' + location.host));")
        c.check(not foreign, f"the page loads nothing from elsewhere ({foreign})")

        # The daemon dies: the notice; it comes back: the notice goes and the status flows again.
        procs.stop_fake()
        c.check(wait_for(lambda: "daemon unreachable since" in text("link"), 10),
                f"the page says the daemon is unreachable ({text('link')!r})")
        time.sleep(1.5)
        procs.start_fake(procs.daemon_port)
        c.check(wait_for(lambda: text("link") == "" and text("mode") == "RUN", 15),
                f"the page recovers after the daemon restarts ({text('link')!r})")
        before = text("progress")
        c.check(wait_for(lambda: text("progress") != before, 5), "the status flows again")
        logs = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        c.check(not logs, f"no errors in the browser's console ({logs[:3]})")

        # skid-view itself goes away: the page says so, and reconnects to a new one on its port.
        listen = page_url.split("://", 1)[1].rstrip("/")
        c.check(procs.stop_view() == 0, "skid-view exits 0 on SIGTERM")
        c.check(wait_for(lambda: "skid-view unreachable since" in text("link"), 10),
                f"the page says skid-view is unreachable ({text('link')!r})")
        procs.start_view(listen=listen)
        c.check(wait_for(lambda: text("link") == "" and text("mode") == "RUN", 20),
                f"the page reconnects to a restarted skid-view ({text('link')!r})")
    finally:
        if driver is not None:
            driver.quit()
        rc = procs.stop()
    c.check(rc == 0, f"skid-view exits 0 on SIGTERM ({rc})")
    c.exit()


if __name__ == "__main__":
    main()
