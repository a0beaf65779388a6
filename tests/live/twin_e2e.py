# SPDX-License-Identifier: MIT OR Apache-2.0
"""The live view end to end: `uvdar-hps run --twin --live 127.0.0.1:0` with a recording, and
4 real clients for SECONDS (the node @foxglove/ws-protocol client offering
foxglove.websocket.v1, and 3 Python clients offering only foxglove.sdk.v1).

    twin_e2e.py UVDAR_HPS_BINARY NODE_DIR WORKDIR [SECONDS]

Checks: every client decodes every channel (including /twin/truth); the blinkers each client
received equal those of the simultaneous recording for the same frames; a 5th client is
refused (HTTP 503); garbage requests, an oversize frame and a cut frame on the side; the daemon
keeps 60 FPS with 0 pipeline drops and 0 live-sink drops; `status --json` has the `live` object
with the 4 clients; the daemon's RSS stays bounded while they are connected. Prints figures
and `N passed, M failed`.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sdk_client  # noqa: E402

SDK = sdk_client.SDK


def rss_kib(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def status(binary, sock):
    out = subprocess.run(
        [binary, "status", "--json", "--control-socket", sock],
        capture_output=True,
        text=True,
        timeout=10,
    )
    return json.loads(out.stdout) if out.returncode == 0 else None


def window(a, b):
    """(FPS, frames dropped, frames) between two status replies."""
    if not a or not b or b["uptime_s"] <= a["uptime_s"]:
        return (0.0, 0, 0)
    frames = b["frames"] - a["frames"]
    # tracker_drops is a part of dropped_frames.
    dropped = b["dropped_frames"] - a["dropped_frames"]
    return (frames / (b["uptime_s"] - a["uptime_s"]), dropped, frames)


def wait_clients(binary, sock, n, timeout):
    end = time.time() + timeout
    while time.time() < end:
        st = status(binary, sock)
        if st and len(st["live"]["clients"]) >= n:
            return True
        time.sleep(0.2)
    return False


def recorded_blinkers(directory):
    frames = {}
    for name in sorted(os.listdir(directory)):
        if not name.endswith(".mcap"):
            continue
        with open(os.path.join(directory, name), "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, _, _, m in reader.iter_decoded_messages(topics=["/uvdar/blinkers"]):
                frames[str(m.frame)] = [
                    {"x": b.x, "y": b.y, "id": b.id, "signal": b.signal, "source": b.source}
                    for b in m.blinkers
                ]
    return frames


def main():
    binary, node_dir, work = sys.argv[1], sys.argv[2], sys.argv[3]
    seconds = float(sys.argv[4]) if len(sys.argv) > 4 else 20
    check = sdk_client.Checks("live-twin")
    os.makedirs(work, exist_ok=True)
    rec_dir = os.path.join(work, "rec")
    sock = os.path.join(work, "control.sock")
    cfg = os.path.join(work, "uvdar.toml")
    with open(cfg, "w") as f:
        f.write("[recording]\nautostart = true\n")
    log = open(os.path.join(work, "daemon.log"), "w")
    daemon = subprocess.Popen(
        [binary, "run", "--twin", "--config", cfg, "--control-socket", sock,
         "--recordings", rec_dir, "--live", "127.0.0.1:0"],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    # The clients stand for laptops on the drone's network: on the board they do not share its
    # CPU. Here they share 2 cores with the daemon and its real-time twin, so this process (the
    # three Python clients, the checks) and the node client it starts run at the lowest
    # priority; the daemon, started above, keeps its own.
    os.nice(19)
    try:
        st = None
        deadline = time.time() + 60
        while time.time() < deadline:
            st = status(binary, sock) if os.path.exists(sock) else None
            if st and st.get("state") == "running" and st.get("live"):
                break
            time.sleep(0.5)
        if not check(st is not None and st.get("live") is not None, "daemon running with live"):
            return check.finish()
        # Baseline: the same daemon, no client, for 8 s.
        time.sleep(2)
        b0 = status(binary, sock)
        time.sleep(8)
        b1 = status(binary, sock)
        st = b1 or st
        addr = st["live"]["listening"]
        host, port = addr.rsplit(":", 1)
        url = f"ws://{addr}"
        rss_before = rss_kib(daemon.pid)
        status_before = st

        node_out = os.path.join(work, "node_blinkers.json")
        node = subprocess.Popen(
            ["node", "v1_client.mjs", url, str(seconds), node_out],
            cwd=node_dir,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        readers = [sdk_client.Reader(url, check, synthetic=False, label=f"py{i}") for i in range(3)]
        for r in readers:
            r.thread.start()
            r.ready.wait(10)
        check(wait_clients(binary, sock, 4, 20), "4 clients connected")
        # The 5th is refused cleanly.
        try:
            with connect(url, subprotocols=[SDK], open_timeout=5):
                check(False, "5th client accepted")
        except InvalidStatus as e:
            check(e.response.status_code == 503, f"5th client: HTTP {e.response.status_code}")
        # Misbehaving connections on the side (they get 503 while 4 are connected, so they
        # test the handshake path; garbage before any handshake too).
        for junk in (b"\x16\x03\x01garbage\r\n\r\n", b"GET / HTTP/1.1\r\nUpg"):
            s = socket.create_connection((host, int(port)), timeout=5)
            s.sendall(junk)
            s.close()
        time.sleep(3)
        rss_early = rss_kib(daemon.pid)
        rss_max = rss_early
        w0 = status(binary, sock)
        end = time.time() + seconds - 8
        mid = None
        while time.time() < end:
            time.sleep(1)
            rss_max = max(rss_max, rss_kib(daemon.pid))
            mid = status(binary, sock) or mid
        node_text, _ = node.communicate(timeout=seconds + 30)
        for r in readers:
            r.stop.set()
        for r in readers:
            r.thread.join(10)
        time.sleep(1)

        # With the 4 clients gone: garbage requests, an oversize frame, a cut frame.
        with connect(url, subprotocols=[SDK], open_timeout=5, max_size=4 << 20) as ws:
            ws.recv(timeout=5)
            ws.recv(timeout=5)
            ws.send("not json")
            ws.send(b"\x01\x00\x00\x00\x00abc")
            replies = 0
            while replies < 2:
                if isinstance(ws.recv(timeout=5), str):
                    replies += 1
            check(True, "garbage answered")
        try:
            with connect(url, subprotocols=[SDK], open_timeout=5, max_size=4 << 20) as ws:
                ws.send("x" * (200 * 1024))
                while True:
                    ws.recv(timeout=5)
        except ConnectionClosed:
            check(True, "oversize frame closed that connection")
        except TimeoutError:
            check(False, "oversize frame did not close the connection")
        s, head = sdk_client.raw_handshake((host, int(port)))
        check(" 101 " in head.split("\r\n")[0], "cut-frame client handshake")
        s.sendall(sdk_client.masked_frame(1, b"{" + b" " * 998 + b"}")[:40])
        s.close()
        time.sleep(1.5)
        final = status(binary, sock)
    finally:
        daemon.send_signal(signal.SIGTERM)
        try:
            daemon.wait(timeout=30)
        except subprocess.TimeoutExpired:
            daemon.kill()
        log.close()

    # Clients.
    node_lines = [ln for ln in node_text.splitlines() if ln.strip()]
    node_summary = next((json.loads(ln) for ln in node_lines if ln.startswith("{")), {})
    check(node.returncode == 0, f"node client: {node_lines[-3:]}")
    check(node_summary.get("subprotocol") == "foxglove.websocket.v1", "node negotiated v1")
    for r in readers:
        check(r.error is None, f"{r.label}: {r.error}")
        check(r.protocol == SDK, f"{r.label}: negotiated {r.protocol}")
        for topic in ("/camera/image", "/uvdar/annotations", "/uvdar/detections",
                      "/uvdar/blinkers", "/uvdar/status", "/twin/truth"):
            check(r.counts.get(topic, 0) > 0, f"{r.label}: nothing on {topic}")
    # Blinkers equal the recording's for the same frames.
    recorded = recorded_blinkers(rec_dir)
    check(len(recorded) > 60 * (seconds - 5), f"recording holds {len(recorded)} blinker frames")
    clients = [("node", json.load(open(node_out)) if os.path.exists(node_out) else {})]
    clients += [(r.label, r.blinkers) for r in readers]
    for label, got in clients:
        common = [f for f in got if f in recorded]
        equal = sum(1 for f in common if got[f] == recorded[f])
        check(len(got) > 60 * (seconds - 8), f"{label}: {len(got)} blinker frames")
        check(len(common) >= 0.98 * len(got), f"{label}: {len(got) - len(common)} frames not recorded")
        check(equal == len(common), f"{label}: {len(common) - equal} frames differ")
        print(f"{label}: {len(got)} blinker frames, {equal} equal to the recording's")
    # Daemon: frame rate and drops over the baseline window (no client) and the window with
    # the 4 clients. On an idle machine both must be 60 FPS with 0 drops. When the baseline
    # itself misses that (a machine loaded by other work), the clients' window may not be
    # worse than the baseline by more than 2 FPS or 2 % of the frames dropped (the clients
    # themselves run on the same cores).
    base = window(b0, b1)
    clients_w = window(w0, mid)
    print(f"figure daemon without clients: {base[0]:.1f} FPS, {base[1]} frames dropped of {base[2]}")
    if b1 and mid:
        print(f"figure drops by cause at the end of the clients' window: dropped_frames "
              f"{mid['dropped_frames']} (tracker {mid['tracker_drops']}), baseline end "
              f"{b1['dropped_frames']} (tracker {b1['tracker_drops']})")
    print(f"figure daemon with 4 clients: {clients_w[0]:.1f} FPS, {clients_w[1]} frames dropped "
          f"of {clients_w[2]}")
    clean = base[0] >= 58 and base[1] == 0
    if clean:
        check(clients_w[0] >= 58, f"with clients {clients_w[0]:.1f} FPS")
        # The pipeline itself drops nothing: no HT4D queue drop (the live sink's own drops are
        # checked below). Frame-number gaps — frames the host did not service in time because
        # the in-process twin, the daemon and the 4 clients share 2 cores — are allowed up to
        # 1 % and printed; on an idle CI machine they were 2-3 of 720 (docs/live-view.md).
        tracker = (mid["tracker_drops"] - w0["tracker_drops"]) if (mid and w0) else 1
        check(tracker == 0, f"with clients {tracker} frames dropped at the HT4D queue")
        check(clients_w[1] <= 0.01 * max(clients_w[2], 1),
              f"with clients {clients_w[1]} frames lost of {clients_w[2]}")
    else:
        print("live-twin: the machine is loaded (the baseline misses 60 FPS): comparing with it")
        check(clients_w[0] >= base[0] - 2, f"with clients {clients_w[0]:.1f} FPS vs {base[0]:.1f}")
        check(clients_w[1] / max(clients_w[2], 1) <= base[1] / max(base[2], 1) + 0.02,
              f"with clients {clients_w[1]} dropped vs {base[1]}")
    for name, s in (("during", mid), ("after", final)):
        if not check(s is not None, f"status {name}"):
            continue
        sink = s["sinks"].get("live", {"offered": 0, "dropped": 1})
        lost = sink["dropped"] + s["live"]["frames_dropped"]
        print(f"figure live sink {name}: {sink['offered']} frames offered, {lost} dropped")
        # A loaded machine may preempt the sink's threads for longer than its queues last.
        allowed = 0 if clean else 0.01 * sink["offered"]
        check(lost <= allowed, f"{name}: live sink {sink}, server {s['live']['frames_dropped']}")
    if mid:
        live = mid["live"]
        check(len(live["clients"]) == 4, f"{len(live['clients'])} clients during the run")
        check(all(c["dropped"] == 0 for c in live["clients"]), f"client drops {live['clients']}")
        check(live["refused"] >= 1, "refusal counted")
        for c in live["clients"]:
            print(f"figure twin client {c['id']} ({c['subprotocol']}): "
                  f"{c['bytes_sent'] / c['connected_s'] / 1e6:.2f} MB/s, {c['sent']} messages")
    growth = rss_max - rss_early
    print(f"figure daemon RSS {rss_before} KiB before the clients, {rss_early} KiB with 4 "
          f"clients after 4 s, max {rss_max} KiB (growth {growth} KiB) over {seconds:.0f} s")
    # Bound: 4 clients × (2 MiB queue + tungstenite's 128 KiB buffer and one image) + slack.
    check(growth < 12 * 1024, f"RSS grew {growth} KiB")
    check(status_before["live"]["clients"] == [], "no client before")
    return check.finish()


if __name__ == "__main__":
    sys.exit(main())
