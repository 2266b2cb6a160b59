#!/usr/bin/python3
"""skid-view's defined behaviour for bad input (docs/view.md, "Bad input"), with Python's own
sockets: a malformed or oversized request 400, another method 405, an unknown path 404, /ws
without an upgrade 400, the Foxglove port's plain HTTP 426 and a handshake without the
subprotocol 400; clients that send half a request, nothing, or an oversized WebSocket message
and clients that never read do not stop the others; a daemon that is down at start is reported
in /status.json and picked up once it listens.

    view_http_test.py SKID_VIEW SOURCE_DIR"""
import base64
import json
import os
import socket
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from view_common import Checks, require_grpc, Processes  # noqa: E402


def host_port(url):
    hp = url.split("://", 1)[1].rstrip("/")
    host, port = hp.rsplit(":", 1)
    return host, int(port)


def raw(addr, data, timeout=5.0):
    """What the server answers to `data` until it closes (or timeout)."""
    s = socket.create_connection(addr, timeout=timeout)
    s.sendall(data)
    out = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            out += chunk
    except socket.timeout:
        out += b"<timeout>"
    s.close()
    return out


def status_line(reply):
    return reply.split(b"\r\n", 1)[0].decode(errors="replace")


class WsClient:
    """A minimal WebSocket client: handshake, then unmasked server frames."""

    def __init__(self, addr, path="/ws", protocol=None, rcvbuf=None):
        self.s = socket.socket()
        if rcvbuf:
            self.s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.s.settimeout(5)
        self.s.connect(addr)
        key = base64.b64encode(os.urandom(16)).decode()
        req = (f"GET {path} HTTP/1.1\r\nHost: {addr[0]}:{addr[1]}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n")
        if protocol:
            req += f"Sec-WebSocket-Protocol: {protocol}\r\n"
        self.s.sendall((req + "\r\n").encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            chunk = self.s.recv(4096)
            if not chunk:
                break
            self.buf += chunk
        head, _, self.buf = self.buf.partition(b"\r\n\r\n")
        self.status = status_line(head)

    def _need(self, n):
        while len(self.buf) < n:
            chunk = self.s.recv(65536)
            if not chunk:
                raise ConnectionError("closed")
            self.buf += chunk

    def frame(self):
        self._need(2)
        op, n = self.buf[0] & 0x0F, self.buf[1] & 0x7F
        pos = 2
        if n == 126:
            self._need(4)
            n, pos = struct.unpack(">H", self.buf[2:4])[0], 4
        elif n == 127:
            self._need(10)
            n, pos = struct.unpack(">Q", self.buf[2:10])[0], 10
        self._need(pos + n)
        data, self.buf = self.buf[pos:pos + n], self.buf[pos + n:]
        return op, data

    def send_text(self, payload):
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
                                if n < 65536 else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.s.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def close(self):
        self.s.close()


def check_tls(c, view_exe, source_dir):
    """--tls-ca: a TLS daemon (a self-signed certificate made by openssl) is reached with its CA
    and not without."""
    import shutil
    import subprocess
    if not shutil.which("openssl"):
        print("SKIP (part): openssl is not installed: no TLS check", flush=True)
        return
    procs = Processes(view_exe, source_dir)
    cert, key = os.path.join(procs.tmp, "cert.pem"), os.path.join(procs.tmp, "key.pem")
    subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", key, "-out", cert,
                    "-days", "1", "-subj", "/CN=localhost", "-addext", "subjectAltName=IP:127.0.0.1,DNS:localhost"],
                   check=True, capture_output=True)
    try:
        procs.start_fake(0, "--tls-cert", cert, "--tls-key", key)
        procs.start_view("--tls-ca", cert)
        c.check(procs.wait_connected(10), "--tls-ca: the TLS daemon's Watch stream")
        procs.stop_fake()
        procs.stop_view()
        procs.start_fake(procs.daemon_port, "--tls-cert", cert, "--tls-key", key)
        procs.start_view()
        time.sleep(2.0)
        _, body = procs.http_get("/status.json")
        c.check(not json.loads(body)["link"]["connected"], "without --tls-ca the TLS daemon is unreachable")
    finally:
        rc = procs.stop()
    c.check(rc == 0, f"skid-view exits 0 on SIGTERM ({rc})")


def main():
    view_exe, source_dir = sys.argv[1:3]
    require_grpc()
    c = Checks()
    procs = Processes(view_exe, source_dir)
    try:
        # The daemon down at start: a port nobody listens on yet.
        probe = socket.socket()
        probe.bind(("127.0.0.1", 0))
        procs.daemon_port = probe.getsockname()[1]
        probe.close()
        page_url, fox_url = procs.start_view()
        page, fox = host_port(page_url), host_port(fox_url)
        time.sleep(1.0)
        _, body = procs.http_get("/status.json")
        link = json.loads(body)["link"]
        c.check(not link["connected"] and link["error"], f"/status.json: the daemon unreachable ({link})")
        procs.start_fake(procs.daemon_port)
        c.check(procs.wait_connected(10), "a daemon that starts later is picked up")

        c.check(status_line(raw(page, b"GARBAGE\r\n\r\n")) == "HTTP/1.1 400 Bad Request", "a malformed request: 400")
        big = b"GET / HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 20000 + b"\r\n\r\n"
        c.check(status_line(raw(page, big)) == "HTTP/1.1 400 Bad Request", "an oversized header: 400")
        r = raw(page, b"POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\nConnection: close\r\n\r\nhi")
        c.check(status_line(r) == "HTTP/1.1 405 Method Not Allowed" and b"Allow: GET, HEAD" in r, "POST: 405 with Allow")
        c.check(status_line(raw(page, b"GET /nope HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")) == "HTTP/1.1 404 Not Found",
                "an unknown path: 404")
        r = raw(page, b"HEAD / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        c.check(status_line(r) == "HTTP/1.1 200 OK" and r.endswith(b"\r\n\r\n"), "HEAD /: 200 without a body")
        c.check(status_line(raw(page, b"GET /ws HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")) == "HTTP/1.1 400 Bad Request",
                "/ws without an upgrade: 400")
        r = raw(page, b"GET / HTTP/1.1\r\nHost: x\r\n\r\nGET /view.js HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")
        c.check(r.count(b"HTTP/1.1 200 OK") == 2 and b"window.skidView" in r, "keep-alive: two requests on one connection")
        c.check(status_line(raw(fox, b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")) == "HTTP/1.1 426 Upgrade Required",
                "the Foxglove port, plain HTTP: 426")
        no_proto = WsClient(fox, "/")
        c.check(no_proto.status == "HTTP/1.1 400 Bad Request", f"a Foxglove handshake without the subprotocol: 400 ({no_proto.status})")
        no_proto.close()
        wrong = WsClient(page, "/elsewhere")
        c.check(wrong.status == "HTTP/1.1 404 Not Found", f"a WebSocket at another path: 404 ({wrong.status})")
        wrong.close()

        # Clients that misbehave, while a good one reads.
        half = socket.create_connection(page)
        half.sendall(b"GET / HTTP/1.1\r\nHo")
        silent = socket.create_connection(page)
        slow = WsClient(page, rcvbuf=4096)  # never reads
        slow_fox = WsClient(fox, "/", protocol="foxglove.websocket.v1", rcvbuf=4096)
        slow_fox.send_text(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": i + 1} for i in range(5)]}).encode())
        big_msg = WsClient(page)
        big_msg.send_text(b"x" * 10000)
        good = WsClient(page)
        c.check(good.status == "HTTP/1.1 101 Switching Protocols", f"a good page client: 101 ({good.status})")
        kinds, t_end, n_status = [], time.monotonic() + 4.0, 0
        while time.monotonic() < t_end:
            op, data = good.frame()
            if op == 1:
                m = json.loads(data)
                kinds.append(m["type"])
                n_status += m["type"] == "status"
        c.check(kinds[:3] == ["hello", "trail", "status"], f"a page gets hello, trail, status first ({kinds[:3]})")
        c.check(n_status >= 0.7 * 20 * 4, f"the good client gets the Watch rate beside the bad ones ({n_status} in 4 s)")
        try:
            closed = False
            while True:
                op, _ = big_msg.frame()
                if op == 8:
                    closed = True
                    break
        except (ConnectionError, socket.timeout, OSError):
            closed = True
        c.check(closed, "a WebSocket message over the limit closes that client")
        for s in (half, silent):
            s.close()
        for w in (slow, slow_fox, big_msg, good):
            w.close()
        status, body = procs.http_get("/")
        c.check(status == 200 and 'id="map"' in body, "the page is served after all that")
        c.check(procs.view.poll() is None, "skid-view still runs")
    finally:
        rc = procs.stop()
    c.check(rc == 0, f"skid-view exits 0 on SIGTERM ({rc})")
    check_tls(c, view_exe, source_dir)
    c.exit()


if __name__ == "__main__":
    main()
