#!/usr/bin/python3
"""docs/examples/operator_client.py against the operator interface with the fake loop
(operator_fake_daemon): status, watch, load, the lease, a one-shot call refused while it is held,
and a bad mission refused with INVALID_ARGUMENT.

    python_client_test.py FAKE_DAEMON CLIENT DESCRIPTOR TMPDIR
"""
import json
import os
import subprocess
import sys

fake, client, descriptor, tmp = sys.argv[1:5]
daemon = subprocess.Popen([fake], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
failures = []


def check(what, ok, detail=""):
    if not ok:
        failures.append("%s %s" % (what, detail))


def run(*args):
    p = subprocess.run([sys.executable, client, "--descriptor", descriptor, "--address", address]
                       + list(args), capture_output=True, text=True, timeout=30)
    return p.returncode, p.stdout, p.stderr


try:
    first = daemon.stdout.readline().split()
    assert first[0] == "port", first
    address = "127.0.0.1:" + first[1]

    rc, out, err = run("status")
    check("status exit", rc == 0, err)
    status = json.loads(out)
    check("status mode", status.get("mode") == "MODE_WAIT_DATA", out)
    check("status hold reason", status.get("hold_reason") == "no mission", out)

    rc, out, err = run("watch", "--rate", "20", "--count", "3")
    lines = out.splitlines()
    check("watch exit", rc == 0, err)
    check("watch lines", len(lines) == 3 and all("mode" in json.loads(l) for l in lines), out)

    path = os.path.join(tmp, "python_client_path.csv")
    with open(path, "w") as f:
        f.write("x,y\n0,0\n2,0\n4,0\n6,0\n")
    rc, out, err = run("load", path, "--id", "py")
    check("load exit", rc == 0, err)
    check("load reply", json.loads(out or "{}").get("mission_id") == "py", out)
    check("load length", abs(json.loads(out or "{}").get("length_m", 0) - 6.0) < 0.05, out)

    with open(path, "w") as f:
        f.write("t,x,y\n0,0,0\n1,1,0\n1,2,0\n")
    rc, out, err = run("load", path)
    check("bad load exit", rc == 65, "%d %s" % (rc, err))
    check("bad load message", "point 2" in err and "does not increase" in err, err)
    os.remove(path)

    rc, lease, err = run("lease-acquire", "--client", "python")
    lease = lease.strip()
    check("lease", rc == 0 and len(lease) == 32, err)
    rc, out, err = run("start")
    check("one-shot start while held", rc == 77 and "python" in err, "%d %s" % (rc, err))
    rc, out, err = run("start", "--lease", lease)
    check("start", rc == 0 and json.loads(out or "{}").get("mission_id") == "py", out + err)
finally:
    daemon.stdin.close()
    daemon.wait(timeout=10)

if failures:
    print("FAILED:\n  " + "\n  ".join(failures))
    sys.exit(1)
print("python client: all checks passed")
