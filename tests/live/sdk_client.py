# SPDX-License-Identifier: MIT OR Apache-2.0
"""A Foxglove WebSocket client offering only `foxglove.sdk.v1` (the `websockets` package), and
the live view's robustness suite.

    sdk_client.py check URL SECONDS synthetic|OUT.json
        one client: subscribes to every channel, decodes every message with the advertised
        FileDescriptorSets (python protobuf) and checks the synthetic content of live_synth
        (crates/uvdar-live/tests/common/synth.rs), or writes the blinkers received by frame.
    sdk_client.py suite LIVE_SYNTH_BINARY
        starts live_synth and runs: 4 clients (3 reading, 1 that stops reading) and a refused 5th,
        the stalled one losing messages and being disconnected while the others lose nothing,
        wrong and missing subprotocols, garbage before the handshake, garbage requests, an
        oversize frame, a disconnect in the middle of a frame; the server keeps serving, takes
        every frame (0 dropped) and the readers keep their rates.

Prints `N passed, M failed`; exits non-zero on a failure.
"""

import base64
import json
import os
import socket
import struct
import subprocess
import sys
import threading
import time

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from websockets.exceptions import ConnectionClosed, ConnectionClosedOK, InvalidStatus
from websockets.sync.client import connect

SDK = "foxglove.sdk.v1"
BASE_NS = 1_700_000_000_000_000_000
FRAME_NS = 16_666_667


class Checks:
    def __init__(self, name):
        self.name = name
        self.passed = 0
        self.failures = []
        self.lock = threading.Lock()

    def __call__(self, ok, what):
        with self.lock:
            if ok:
                self.passed += 1
            else:
                self.failures.append(what)
        return ok

    def finish(self):
        for f in self.failures[:30]:
            print(f"FAIL {self.name}: {f}")
        print(f"{self.name}: {self.passed} passed, {len(self.failures)} failed")
        return 0 if not self.failures else 1


def message_class(channel):
    fds = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def check_synthetic(check, topic, m, ts):
    n, rem = divmod(ts - BASE_NS, FRAME_NS)
    check(rem == 0, f"{topic}: timestamp {ts} off the frame grid")
    check(m.timestamp.seconds * 1_000_000_000 + m.timestamp.nanos == ts, f"{topic}: header stamp")
    if topic == "/camera/image":
        d = m.data
        check((m.width, m.height, m.step, m.encoding) == (752, 480, 752, "mono8"), "image header")
        check(len(d) == 752 * 480 and int.from_bytes(d[:8], "little") == n, f"image frame {n}")
        check(all(d[i] == (i * 7) % 251 for i in (8, 1000, 123457, len(d) - 1)), "image pixels")
    elif topic == "/uvdar/blinkers":
        b = m.blinkers[0]
        bits = "".join("1" if (n >> k) & 1 else "0" for k in range(8))
        check(m.frame == n and (b.x, b.y) == (n % 700, 240), f"blinker {n} position")
        check(b.id == n % 7 - 1 and b.signal == bits, f"blinker {n} id/signal {b.id} {b.signal}")
        check(b.source == ("visible" if n % 2 == 0 else "hough"), "blinker source")
        check(abs(b.yaw - n * 0.001) < 1e-9 and not b.HasField("pitch"), "blinker yaw/pitch")
    elif topic == "/uvdar/detections":
        check(m.frame == n and m.markers[0].x == n % 700 and m.words[0].marker, "detections")
    elif topic == "/uvdar/annotations":
        label = str(n % 7 - 1) if n % 7 >= 1 else "?"
        check(len(m.texts) == 1 and m.texts[0].text == label, "annotation label")
    elif topic == "/twin/truth":
        e = m.emitters[0]
        check(e.x == n + 0.5 and e.visible == (n % 2 == 0), "truth")
    elif topic == "/uvdar/status":
        check(n % 60 == 0 and m.state == "running" and m.frames == n, "status")
    else:
        check(False, f"unexpected topic {topic}")


class Reader:
    """One client that subscribes to everything and decodes what arrives."""

    def __init__(self, url, check, synthetic=True, label="reader"):
        self.url, self.check, self.synthetic, self.label = url, check, synthetic, label
        self.counts = {}
        self.frames = {}  # topic -> list of frame numbers (from the timestamps)
        self.blinkers = {}
        self.statuses = []
        self.protocol = None
        self.error = None
        self.stop = threading.Event()
        self.ready = threading.Event()
        self.thread = threading.Thread(target=self.run, daemon=True)

    def run(self):
        try:
            with connect(self.url, subprotocols=[SDK], max_size=4 << 20, open_timeout=5) as ws:
                self.protocol = ws.subprotocol
                info = json.loads(ws.recv(timeout=5))
                self.check(info["op"] == "serverInfo" and info["capabilities"] == [], "serverInfo")
                adv = json.loads(ws.recv(timeout=5))
                self.check(adv["op"] == "advertise", "advertise")
                subs = {}
                for i, ch in enumerate(adv["channels"]):
                    self.check(ch["encoding"] == "protobuf", "encoding")
                    self.check(ch["schemaEncoding"] == "protobuf", "schemaEncoding")
                    subs[100 + i] = (ch["topic"], message_class(ch))
                    self.counts[ch["topic"]] = 0
                    self.frames[ch["topic"]] = []
                req = [{"id": s, "channelId": ch["id"]} for s, ch in zip(subs, adv["channels"])]
                ws.send(json.dumps({"op": "subscribe", "subscriptions": req}))
                self.ready.set()
                while not self.stop.is_set():
                    try:
                        data = ws.recv(timeout=0.5)
                    except TimeoutError:
                        continue
                    if isinstance(data, str):
                        self.statuses.append(json.loads(data))
                        continue
                    op, sub, ts = struct.unpack_from("<BIQ", data)
                    self.check(op == 1 and sub in subs, f"message data header {op} {sub}")
                    topic, cls = subs[sub]
                    m = cls.FromString(data[13:])
                    self.counts[topic] += 1
                    self.frames[topic].append((ts - BASE_NS) // FRAME_NS)
                    if self.synthetic:
                        check_synthetic(self.check, topic, m, ts)
                    if topic == "/uvdar/blinkers":
                        self.blinkers[str(m.frame)] = [
                            {"x": b.x, "y": b.y, "id": b.id, "signal": b.signal, "source": b.source}
                            for b in m.blinkers
                        ]
        except ConnectionClosedOK:
            pass  # the server shutting down (1001) at the end of a run
        except Exception as e:  # noqa: BLE001 - reported as a failure
            self.error = f"{type(e).__name__}: {e}"
            self.ready.set()


def check_mode(url, seconds, mode):
    check = Checks("sdk-client")
    r = Reader(url, check, synthetic=(mode == "synthetic"))
    r.thread.start()
    time.sleep(seconds)
    r.stop.set()
    r.thread.join(5)
    check(r.error is None, f"client error {r.error}")
    check(r.protocol == SDK, f"negotiated {r.protocol}")
    check(len(r.counts) >= 5, f"channels {list(r.counts)}")
    for topic, n in r.counts.items():
        check(n > 0, f"no message on {topic}")
    if mode != "synthetic":
        with open(mode, "w") as f:
            json.dump(r.blinkers, f)
    print(json.dumps({"client": "python-websockets", "subprotocol": r.protocol, "counts": r.counts}))
    return check.finish()


# --- raw sockets for the misbehaving clients -------------------------------------------------


def raw_handshake(addr, protocols=SDK, rcvbuf=None):
    host, port = addr
    s = socket.socket()
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(5)
    s.connect((host, port))
    key = base64.b64encode(os.urandom(16)).decode()
    req = (
        f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
        f"Sec-WebSocket-Protocol: {protocols}\r\n\r\n"
    )
    s.sendall(req.encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(1)
        if not chunk:
            break
        head += chunk
    return s, head.decode(errors="replace")


def masked_frame(opcode, payload):
    mask = os.urandom(4)
    n = len(payload)
    if n < 126:
        head = struct.pack("!BB", 0x80 | opcode, 0x80 | n)
    elif n < 65536:
        head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, n)
    else:
        head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, n)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def read_synth_status(proc, state):
    for line in proc.stdout:
        line = line.rstrip("\n")
        if line.startswith("status ") or line.startswith("final "):
            kind, _, js = line.partition(" ")
            state[kind] = json.loads(js)
        elif line.startswith("figure "):
            state.setdefault("figures", []).append(line)


def wait_for(pred, timeout):
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return True
        time.sleep(0.1)
    return False


def suite(binary):
    check = Checks("live-suite")
    seconds = 20
    proc = subprocess.Popen(
        [binary, "--seconds", str(seconds), "--timeout-ms", "2000"],
        stdout=subprocess.PIPE,
        text=True,
    )
    first = proc.stdout.readline().split()
    addr = first[1].rsplit(":", 1)
    addr = (addr[0], int(addr[1]))
    url = f"ws://{addr[0]}:{addr[1]}"
    state = {}
    threading.Thread(target=read_synth_status, args=(proc, state), daemon=True).start()

    # Wrong and missing subprotocols: HTTP 400, before any slot is taken.
    for offered in (["foxglove.websocket.v2"], None):
        try:
            with connect(url, subprotocols=offered, open_timeout=5):
                check(False, f"{offered} accepted")
        except InvalidStatus as e:
            check(e.response.status_code == 400, f"{offered}: HTTP {e.response.status_code}")
    # Garbage instead of a handshake, and a handshake cut in the middle.
    for junk in (b"\x16\x03\x01\x02\x00garbage\r\n\r\n", b"GET / HTTP/1.1\r\nHost: x\r\nUpg"):
        s = socket.create_connection(addr, timeout=5)
        s.sendall(junk)
        s.close()

    readers = [Reader(url, check, label=f"reader{i}") for i in range(3)]
    for r in readers:
        r.thread.start()
        r.ready.wait(5)
    # The 4th client subscribes to everything and then stops reading (small receive buffer).
    stalled, head = raw_handshake(addr, rcvbuf=32 * 1024)
    check(" 101 " in head.split("\r\n")[0], f"stalled client handshake: {head[:40]}")
    check(f"Sec-WebSocket-Protocol: {SDK}" in head or f"sec-websocket-protocol: {SDK}" in head,
          "subprotocol echoed")
    subs = [{"id": i, "channelId": i} for i in range(1, 7)]
    stalled.sendall(masked_frame(1, json.dumps({"op": "subscribe", "subscriptions": subs}).encode()))
    time.sleep(0.5)
    # The 5th is refused cleanly.
    try:
        with connect(url, subprotocols=[SDK], open_timeout=5):
            check(False, "5th client accepted")
    except InvalidStatus as e:
        check(e.response.status_code == 503, f"5th client: HTTP {e.response.status_code}")
        check(b"clients at most" in e.response.body, "503 says why")
    # The stalled client loses its own messages, then is disconnected after client_timeout.
    check(
        wait_for(lambda: any(c["dropped"] > 0 for c in state.get("status", {}).get("clients", [])), 6),
        "the stalled client drops",
    )
    check(wait_for(lambda: state.get("status", {}).get("timed_out", 0) >= 1, 8), "stalled client timed out")
    stalled.close()

    # Garbage requests on an open connection: status replies, the connection keeps working.
    with connect(url, subprotocols=[SDK], max_size=4 << 20, open_timeout=5) as ws:
        ws.recv(timeout=5)
        ws.recv(timeout=5)
        for junk in ("not json", '{"op":"setParameters","parameters":[]}', '{"op":"subscribe"}',
                     '{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}'):
            ws.send(junk)
        ws.send(b"\x01\x00\x00\x00\x00abc")
        replies = []
        while len(replies) < 5:
            m = ws.recv(timeout=5)
            if isinstance(m, str):
                replies.append(json.loads(m))
        check(all(r["op"] == "status" and r["level"] in (1, 2) for r in replies), f"replies {replies}")
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 4}]}))
        got = ws.recv(timeout=5)
        check(isinstance(got, bytes) and got[0] == 1, "still served after garbage")
    # An oversize frame closes that connection only.
    try:
        with connect(url, subprotocols=[SDK], open_timeout=5, max_size=4 << 20) as ws:
            ws.send("x" * (200 * 1024))
            deadline = time.time() + 5
            while time.time() < deadline:
                ws.recv(timeout=5)
            check(False, "oversize frame did not close the connection")
    except ConnectionClosed as e:
        check(e.rcvd is None or e.rcvd.code in (1009, 1002), f"oversize close {e.rcvd}")
    # A disconnect in the middle of a frame.
    s, head = raw_handshake(addr)
    check(" 101 " in head.split("\r\n")[0], "mid-frame client handshake")
    frame = masked_frame(1, b"{" + b" " * 998 + b"}")
    s.sendall(frame[:40])
    s.close()

    check(proc.poll() is None, "the scenario took longer than the server's run")
    proc.wait(timeout=40)
    for r in readers:
        r.stop.set()
    for r in readers:
        r.thread.join(5)
    time.sleep(0.2)
    final = state.get("final", {})
    for r in readers:
        check(r.error is None, f"{r.label}: {r.error}")
        check(r.protocol == SDK, f"{r.label}: negotiated {r.protocol}")
        blink = r.frames.get("/uvdar/blinkers", [])
        gaps = sum(1 for a, b in zip(blink, blink[1:]) if b != a + 1)
        check(len(blink) > 0 and gaps == 0, f"{r.label}: {gaps} gaps in blinkers")
        span = (blink[-1] - blink[0] + 1) / 60 if blink else 0
        images = r.counts.get("/camera/image", 0)
        check(span > 8 and images >= 9.5 * span * 0.95, f"{r.label}: {images} images in {span:.1f} s")
        status = r.frames.get("/uvdar/status", [])
        check(len(status) >= int(span) - 1, f"{r.label}: {len(status)} status messages")
        print(f"{r.label}: {sum(r.counts.values())} messages over {span:.1f} s, {images} images")
    clients = final.get("clients", [])
    check(final.get("frames_dropped") == 0, f"frames dropped {final.get('frames_dropped')}")
    check(final.get("frames_offered", 0) >= 60 * seconds * 0.95, f"frames {final.get('frames_offered')}")
    check(final.get("refused", 0) >= 1, "refusal counted")
    check(final.get("timed_out", 0) >= 1, "timeout counted")
    check(final.get("bad_handshakes", 0) >= 3, f"bad handshakes {final.get('bad_handshakes')}")
    for c in clients:
        check(c["dropped"] == 0, f"client {c['id']} dropped {c['dropped']}")
    for f in state.get("figures", []):
        print(f)
    return check.finish()


def main():
    if len(sys.argv) >= 5 and sys.argv[1] == "check":
        return check_mode(sys.argv[2], float(sys.argv[3]), sys.argv[4])
    if len(sys.argv) == 3 and sys.argv[1] == "suite":
        return suite(sys.argv[2])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main())
