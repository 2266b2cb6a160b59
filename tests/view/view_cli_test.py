#!/usr/bin/python3
"""skid-view's command line under the project's convention (programs/runtime/tool_cli.hpp): --help with
the exit codes, --version, sysexits codes for bad flags (64), an unreadable token file (66) and
a port in use (71), each failure one line "skid-view: ...".

    view_cli_test.py SKID_VIEW"""
import os
import socket
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_common import Checks  # noqa: E402


def run(exe, *args):
    p = subprocess.run([exe, *args], capture_output=True, text=True, timeout=20)
    return p.returncode, p.stdout + p.stderr


def main():
    exe = sys.argv[1]
    c = Checks()
    rc, out = run(exe, "--help")
    c.check(rc == 0 and "Exit codes" in out and "71" in out and "--foxglove" in out, "--help: 0, with the exit codes")
    rc, out = run(exe, "--version")
    c.check(rc == 0 and out.startswith("skid-view ") and "(git " in out, f"--version ({out.strip()})")
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    busy_port = busy.getsockname()[1]
    for args, code, text in [
            (["--rate-hz", "nan"], 64, "--rate-hz"),
            (["--rate-hz", "100"], 64, "--rate-hz"),
            (["--stall-s", "inf"], 64, "--stall-s"),
            (["--footprint-width-m", "-1"], 64, "--footprint-width-m"),
            (["--daemon", "nohost"], 64, "--daemon"),
            (["--daemon", "127.0.0.1:0"], 64, "--daemon"),
            (["--listen", "127.0.0.1:99999"], 64, "--listen '127.0.0.1:99999'"),
            (["--listen", "256.1.1.1:80"], 64, "--listen '256.1.1.1:80'"),
            (["--foxglove", "127.0.0.1:x"], 64, "--foxglove '127.0.0.1:x'"),
            (["--foxglove", "8765"], 64, "--foxglove '8765'"),
            (["--bogus"], 64, "--bogus"),
            (["--token-file", "/nonexistent/token"], 66, "/nonexistent/token"),
            (["--tls-ca", "/nonexistent/ca.pem"], 66, "--tls-ca /nonexistent/ca.pem"),
            (["--tls-ca", "/dev/null"], 66, "--tls-ca /dev/null"),
            (["--listen", f"127.0.0.1:{busy_port}"], 71, "--listen"),
            (["--listen", "127.0.0.1:0", "--foxglove", f"127.0.0.1:{busy_port}"], 71, "--foxglove")]:
        rc, out = run(exe, *args)
        lines = [l for l in out.splitlines() if l.strip()]
        c.check(rc == code and text in out and lines and lines[0].startswith("skid-view: ") and len(lines) <= 2,
                f"{' '.join(args)}: exit {code} naming {text!r} ({rc}: {out.strip()[:200]!r})")
    busy.close()
    c.exit()


if __name__ == "__main__":
    main()
