"""What skid-view's tests share (docs/view.md, "Tests"): the fake daemon and skid-view as
processes, stopped whatever happens; skips (exit 77) with a message when a tool is missing."""
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
SKIP = 77


def skip(message):
    print(f"SKIP: {message}", flush=True)
    sys.exit(SKIP)


CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def require_browser():
    """Debian's chromium, chromium-driver and python3-selenium, or skip."""
    if not os.access(CHROMIUM, os.X_OK) or not os.access(DRIVER, os.X_OK):
        skip("chromium or chromium-driver is not installed (apt-get install chromium chromium-driver)")
    try:
        import selenium  # noqa: F401
    except ImportError:
        skip("python3-selenium is not installed")


def start_browser(user_dir):
    """Headless chromium through chromium-driver: 1500 x 1100 CSS px at scale 1 (so that a
    screenshot's pixels are the page's CSS pixels), its profile in user_dir."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--force-device-scale-factor=1", "--window-size=1500,1100", "--no-first-run",
              "--disable-extensions", "--disable-background-networking", f"--user-data-dir={user_dir}"):
        opts.add_argument(a)
    driver = webdriver.Chrome(service=Service(DRIVER), options=opts)
    driver.set_page_load_timeout(30)
    return driver


def wait_for(cond, timeout_s, step_s=0.1):
    """True once cond() is true within timeout_s; an exception from cond (an element mid-update)
    counts as not yet."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        try:
            if cond():
                return True
        except Exception:
            pass
        time.sleep(step_s)
    return False


def require_grpc():
    """The fake daemon's python3-grpcio, or skip."""
    try:
        import grpc  # noqa: F401
    except ImportError:
        skip("python3-grpcio is not installed (the fake daemon needs it)")


class Processes:
    """The fake daemon and skid-view; stop() ends every process started, by its pid."""

    def __init__(self, view_exe, source_dir):
        self.view_exe, self.source_dir = view_exe, source_dir
        self.tmp = tempfile.mkdtemp(prefix="skid-view-test-")
        self.fake = self.view = None
        self.daemon_port = 0
        self.t0 = time.time()
        self.page_url = self.foxglove_url = None

    def start_fake(self, port=0, *extra):
        self.fake = subprocess.Popen(
            [sys.executable, os.path.join(HERE, "fake_watch_daemon.py"), "--source-dir", self.source_dir,
             "--proto-out", os.path.join(self.tmp, "pb"), "--port", str(port), "--t0", repr(self.t0), *extra],
            stdout=subprocess.PIPE, text=True)
        line = self.fake.stdout.readline().split()
        if len(line) != 2 or line[0] != "port":
            raise RuntimeError(f"the fake daemon did not start: {line}")
        self.daemon_port = int(line[1])
        return self.daemon_port

    def stop_fake(self):
        if self.fake and self.fake.poll() is None:
            self.fake.send_signal(signal.SIGKILL)  # a daemon that dies, not one that says goodbye
            self.fake.wait(timeout=10)
        self.fake = None

    def start_view(self, *extra, listen="127.0.0.1:0"):
        self.view_log = open(os.path.join(self.tmp, "view.err"), "a")
        self.view = subprocess.Popen(
            [self.view_exe, "--daemon", f"127.0.0.1:{self.daemon_port}", "--listen", listen,
             "--foxglove", "127.0.0.1:0", *extra], stdout=subprocess.PIPE, stderr=self.view_log, text=True)
        line = self.view.stdout.readline()
        m = re.match(r"skid-view page (http://\S+) foxglove (ws://\S+) daemon", line)
        if not m:
            raise RuntimeError(f"skid-view did not start: {line!r}")
        self.page_url, self.foxglove_url = m.group(1), m.group(2)
        return self.page_url, self.foxglove_url

    def http_get(self, path, timeout=5):
        with urllib.request.urlopen(self.page_url.rstrip("/") + path, timeout=timeout) as r:
            return r.status, r.read().decode()

    def wait_connected(self, timeout_s=15):
        import json
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                _, body = self.http_get("/status.json")
                if json.loads(body)["link"]["connected"]:
                    return True
            except OSError:
                pass
            time.sleep(0.1)
        return False

    def stop_view(self):
        """SIGTERM to skid-view; its exit code."""
        if self.view and self.view.poll() is None:
            self.view.send_signal(signal.SIGTERM)
            try:
                self.view.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.view.kill()
                self.view.wait()
        return self.view.returncode if self.view else None

    def stop(self):
        """Every process started: the fake, then skid-view; skid-view's exit code. The scratch
        folder goes too (SKID_VIEW_KEEP_TMP=1 keeps it: skid-view's log, the map's screenshot)."""
        self.stop_fake()
        rc = self.stop_view()
        if os.environ.get("SKID_VIEW_KEEP_TMP") == "1":
            print(f"scratch folder kept: {self.tmp}", flush=True)
        else:
            shutil.rmtree(self.tmp, ignore_errors=True)
        return rc


class Checks:
    def __init__(self):
        self.failures = []

    def check(self, ok, what):
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            self.failures.append(what)

    def exit(self):
        if self.failures:
            print(f"{len(self.failures)} check(s) failed", flush=True)
            sys.exit(1)
        sys.exit(0)
