#!/usr/bin/python3
# SPDX-License-Identifier: MIT OR Apache-2.0
"""The ROS 1 output against real ROS: rosmaster, rospy with genpy classes generated from the
repository's .msg files, rostopic.

    check_ros.py synthetic BIN     the uvdar-ros crate's example publisher (ros_synthetic)
    check_ros.py daemon BIN OUT    `BIN run --twin --ros-master ...` (the daemon on the twin);
                                   writes OUT/ros.json (messages received) and OUT/rec/*.mcap for
                                   compare_mcap.py

Runs with Debian's /usr/bin/python3 (rospy, genpy are Debian packages). Prints one line per
check, the benchmark figures, and `N passed, M failed` last.
"""

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
MSG_DIR = os.path.join(REPO, "ros", "msg")
WORK = tempfile.mkdtemp(prefix="uvdar-ros-check-")
PYDIR = os.path.join(WORK, "py")

RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("ok   " if ok else "FAIL ") + name + (f": {detail}" if detail else ""), flush=True)
    return ok


def generate_classes():
    """genpy classes for uvdar_core from ros/msg (as catkin would build them)."""
    out = os.path.join(PYDIR, "uvdar_core", "msg")
    os.makedirs(out, exist_ok=True)
    gen = "/usr/lib/genpy/genmsg_py.py"
    for f in sorted(os.listdir(MSG_DIR)):
        if f.endswith(".msg"):
            subprocess.run([sys.executable, gen, "-p", "uvdar_core", f"-Iuvdar_core:{MSG_DIR}",
                            f"-Istd_msgs:{MSG_DIR}/std_msgs", "-o", out, os.path.join(MSG_DIR, f)],
                           check=True)
    subprocess.run([sys.executable, gen, "--initpy", "-p", "uvdar_core", "-o", out], check=True)
    open(os.path.join(PYDIR, "uvdar_core", "__init__.py"), "w").close()
    sys.path.insert(0, PYDIR)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def ros_env(port):
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}/", ROS_IP="127.0.0.1",
               ROS_HOME=os.path.join(WORK, "roshome"), ROS_LOG_DIR=os.path.join(WORK, "roslog"),
               PYTHONPATH=PYDIR + os.pathsep + env.get("PYTHONPATH", ""))
    env.pop("ROS_HOSTNAME", None)
    return env


class Master:
    def __init__(self, port):
        self.port = port
        self.proc = None

    def start(self):
        log = open(os.path.join(WORK, f"rosmaster-{time.time():.0f}.log"), "w")
        self.proc = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)], env=ros_env(self.port),
                                     stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        import xmlrpc.client
        t0 = time.monotonic()
        while time.monotonic() - t0 < 20:
            try:
                xmlrpc.client.ServerProxy(f"http://127.0.0.1:{self.port}/").getPid("/check")
                return time.monotonic()
            except OSError:
                time.sleep(0.05)
        raise RuntimeError("rosmaster did not start")

    def kill(self):
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def state(self):
        import xmlrpc.client
        return xmlrpc.client.ServerProxy(f"http://127.0.0.1:{self.port}/").getSystemState("/check")


def wait_registered(master, node, topic, timeout=10):
    """Seconds until the master lists `node` as a publisher of `topic` again, or None."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            pubs = {t: n for t, n in master.state()[2][0]}
            if node in pubs.get(topic, []):
                return time.monotonic()
        except OSError:
            pass
        time.sleep(0.05)
    return None


class Publisher:
    """A process under test that prints its status as JSON lines on stdout (ros_synthetic)."""

    def __init__(self, argv, env):
        self.proc = subprocess.Popen(argv, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=open(os.path.join(WORK, "publisher.err"), "w"), text=True)
        self.statuses = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.proc.stdout:
            try:
                self.statuses.append((time.monotonic(), json.loads(line)))
            except ValueError:
                pass

    def last(self):
        return self.statuses[-1][1] if self.statuses else {}

    def wait_status(self, pred, timeout):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if self.statuses and pred(self.statuses[-1][1]):
                return time.monotonic()
            time.sleep(0.02)
        return None

    def rss_kib(self):
        with open(f"/proc/{self.proc.pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return 0

    def stop(self, timeout=5):
        t0 = time.monotonic()
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        return time.monotonic() - t0


def topic_status(st, name):
    for t in st.get("topics", []):
        if t["name"] == name:
            return t
    return {}


class Counter:
    def __init__(self):
        self.lock = threading.Lock()
        self.times = []
        self.msgs = []
        self.latency_ns = []

    def __call__(self, msg):
        now = time.time_ns()
        with self.lock:
            self.times.append(time.monotonic())
            if len(self.msgs) < 2000:
                self.msgs.append(msg)
            stamp = getattr(msg, "stamp", None)
            if stamp is not None:
                self.latency_ns.append(now - stamp.to_nsec())

    def count_since(self, t):
        with self.lock:
            return sum(1 for x in self.times if x >= t)


def raw_subscribe(port_tcpros, topic, md5, rcvbuf=None):
    s = socket.create_connection(("127.0.0.1", port_tcpros), timeout=5)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    fields = [f"callerid=/raw", f"topic={topic}", f"md5sum={md5}", "type=*"]
    body = b"".join(struct.pack("<I", len(f)) + f.encode() for f in fields)
    s.sendall(struct.pack("<I", len(body)) + body)
    (n,) = struct.unpack("<I", recv_exact(s, 4))
    recv_exact(s, n)
    return s


def recv_exact(s, n):
    buf = b""
    while len(buf) < n:
        chunk = s.recv(n - len(buf))
        if not chunk:
            raise EOFError
        buf += chunk
    return buf


def tcpros_port_of(node_uri, topic):
    import xmlrpc.client
    code, _, proto = xmlrpc.client.ServerProxy(node_uri).requestTopic("/check", topic, [["TCPROS"]])
    assert code == 1, proto
    return proto[2]


def pct(values, p):
    v = sorted(values)
    return v[min(len(v) - 1, int(len(v) * p / 100))] if v else float("nan")


def rate(counter, t0, t1):
    with counter.lock:
        n = sum(1 for x in counter.times if t0 <= x < t1)
    return n / (t1 - t0)


def synthetic(binary):
    import rospy
    from std_msgs.msg import Float32
    from sensor_msgs.msg import Image
    from uvdar_core.msg import ImagePointsWithFloatStamped

    port = free_port()
    env = ros_env(port)
    os.environ.update(env)
    env["UVDAR_ROS_IMAGE_HZ"] = "30"
    master = Master(port)
    pub = Publisher([binary, f"http://127.0.0.1:{port}/", "0", "60"], env)
    try:
        # 1. No master: the node runs and says `connecting`.
        t = pub.wait_status(lambda s: s.get("state") == "connecting" and s.get("reason"), 10)
        check("no master: status is connecting with a reason", t, json.dumps(pub.last().get("reason")))
        time.sleep(1.5)
        check("no master: still connecting, retrying", pub.last().get("state") == "connecting")

        # 2. The master appears: the node registers by itself.
        t_up = master.start()
        t = pub.wait_status(lambda s: s.get("state") == "registered", 10)
        check("master started later: registered within 5 s", t and t - t_up < 5.0,
              f"{(t or float('nan')) - t_up:.2f} s")

        rospy.init_node("uvdar_ros_check", anonymous=True, disable_signals=True)
        subs = {}
        names = {
            "blinkers": ("/uav1/uvdar/blinkers_seen", ImagePointsWithFloatStamped),
            "framerate": ("/uav1/uvdar/estimated_framerate", Float32),
            "markers": ("/uvdar_fpga/detector_node/markers", ImagePointsWithFloatStamped),
            "sun": ("/uvdar_fpga/detector_node/sun_pts", ImagePointsWithFloatStamped),
            "image": ("/uvdar_fpga/camera_node/frames", Image),
        }
        for key, (topic, cls) in names.items():
            c = Counter()
            subs[key] = (rospy.Subscriber(topic, cls, c, queue_size=200), c)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10 and not all(c.msgs for _, c in subs.values()):
            time.sleep(0.05)
        check("typed rospy subscriptions connect (md5sums accepted) on every topic",
              all(c.msgs for _, c in subs.values()), str({k: len(c.msgs) for k, (_, c) in subs.items()}))
        time.sleep(0.5)
        w0 = time.monotonic()
        time.sleep(4.0)
        w1 = time.monotonic()
        rates = {k: rate(c, w0, w1) for k, (_, c) in subs.items()}
        check("rates: markers, sun_pts, blinkers, framerate at 60 Hz (±10 %)",
              all(54 <= rates[k] <= 66 for k in ("markers", "sun", "blinkers", "framerate")),
              " ".join(f"{k}={v:.1f}" for k, v in rates.items()))
        check("rates: images throttled to image_hz = 30 (±15 %)", 25.5 <= rates["image"] <= 34.5,
              f"{rates['image']:.1f} Hz")

        m = subs["markers"][1].msgs[-1]
        hdr = m._connection_header
        check("connection header: md5sum and full definition equal genpy's",
              hdr["md5sum"] == ImagePointsWithFloatStamped._md5sum
              and hdr["message_definition"] == ImagePointsWithFloatStamped._full_text
              and subs["image"][1].msgs[-1]._connection_header["message_definition"] == Image._full_text
              and subs["framerate"][1].msgs[-1]._connection_header["message_definition"] == Float32._full_text)
        check("markers: 752x480, three points with value 1.0",
              m.image_width == 752 and m.image_height == 480 and len(m.points) == 3
              and all(p.value == 1.0 for p in m.points) and [p.y for p in m.points] == [200.0, 210.0, 220.0])
        b = subs["blinkers"][1].msgs[-1]
        check("blinkers: values are the ids (upstream rule)", [p.value for p in b.points] == [0.0, 1.0, 2.0])
        check("framerate: 60.0", subs["framerate"][1].msgs[-1].data == 60.0)
        img = subs["image"][1].msgs[-1]
        check("image: mono8 752x480", img.encoding == "mono8" and img.width == 752 and img.height == 480
              and img.step == 752 and len(img.data) == 752 * 480)
        check("stamps are wall-clock time", abs(m.stamp.to_sec() - time.time()) < 5)

        lat = [x / 1e6 for x in subs["markers"][1].latency_ns[-240:]]
        print(f"bench: offer->rospy callback latency (markers, synthetic): p50 {pct(lat, 50):.2f} ms, "
              f"p99 {pct(lat, 99):.2f} ms over {len(lat)} messages", flush=True)

        out = subprocess.run(["rostopic", "echo", "-n", "1", names["markers"][0]], env=env,
                             capture_output=True, text=True, timeout=30)
        check("rostopic echo -n 1 prints a markers message",
              "image_width: 752" in out.stdout and "value: 1.0" in out.stdout, out.stderr.strip()[-200:])
        out = subprocess.run(["rostopic", "echo", "-n", "1", names["framerate"][0]], env=env,
                             capture_output=True, text=True, timeout=30)
        check("rostopic echo -n 1 prints the frame rate", "data: 60.0" in out.stdout, out.stderr.strip()[-200:])

        # 3. The master is killed and restarted.
        st = pub.last()
        regs = st.get("registrations", 0)
        master.kill()
        k0 = time.monotonic()
        t = pub.wait_status(lambda s: s.get("state") == "connecting", 5)
        check("master killed: status says connecting", t, json.dumps(pub.last().get("reason")))
        time.sleep(max(0.0, 2.0 - (time.monotonic() - k0)))
        k1 = time.monotonic()
        got = subs["markers"][1].count_since(k0)
        check("master down: existing subscribers keep receiving", got >= 0.8 * 60 * (k1 - k0),
              f"{got} in {k1 - k0:.1f} s")
        t_up = master.start()
        t_reg = wait_registered(master, "/uav1/uvdar_hps", names["framerate"][0])
        check("master restarted: the node is registered again within 5 s", t_reg and t_reg - t_up < 5.0,
              f"{(t_reg or float('nan')) - t_up:.2f} s")
        # A new subscriber (a fresh process) gets a message.
        out = subprocess.run(["rostopic", "echo", "-n", "1", names["framerate"][0]], env=env,
                             capture_output=True, text=True, timeout=30)
        t_msg = time.monotonic()
        check("master restarted: a new subscriber (rostopic, a fresh process) receives", "data: 60.0" in out.stdout,
              f"{t_msg - t_up:.2f} s after the master's start, rostopic's start-up included")
        t = pub.wait_status(lambda s: s.get("state") == "registered" and s.get("registrations", 0) > regs, 5)
        check("master restarted: status registered, registrations counted", t,
              f"registrations {pub.last().get('registrations')}")

        # 4. A subscriber that stops reading (images, 360 KiB each at 30 Hz): bounded memory,
        #    drops counted, the others keep their rate.
        node_uri = pub.last()["node_uri"]
        tport = tcpros_port_of(node_uri, names["image"][0])
        rss0 = pub.rss_kib()
        drop0 = topic_status(pub.last(), names["image"][0]).get("dropped", 0)
        stalled = raw_subscribe(tport, names["image"][0], Image._md5sum, rcvbuf=4096)
        stall_s = float(os.environ.get("UVDAR_ROS_STALL_S", "10"))
        s0 = time.monotonic()
        rss_max = rss0
        while time.monotonic() - s0 < stall_s:
            time.sleep(0.5)
            rss_max = max(rss_max, pub.rss_kib())
        s1 = time.monotonic()
        rates = {k: rate(subs[k][1], s0 + 1, s1) for k in ("markers", "image")}
        st = pub.last()
        drops = topic_status(st, names["image"][0]).get("dropped", 0) - drop0
        check(f"stalled subscriber for {stall_s:.0f} s: others keep their rate",
              54 <= rates["markers"] <= 66 and 25.5 <= rates["image"] <= 34.5,
              f"markers {rates['markers']:.1f} Hz, image {rates['image']:.1f} Hz")
        check("stalled subscriber: its drops are counted", drops > 0, f"{drops} dropped")
        grow = (rss_max - rss0) / 1024
        check("stalled subscriber: RSS stays within its bound (queue 2 MiB + slack)", grow < 12,
              f"RSS {rss0 / 1024:.1f} -> max {rss_max / 1024:.1f} MiB")
        stalled.close()

        # 5. Subscribers that disconnect in the middle of a message.
        for _ in range(5):
            s = raw_subscribe(tport, names["image"][0], Image._md5sum)
            recv_exact(s, 1000)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            s.close()
        time.sleep(1.5)
        st = pub.last()
        m0 = time.monotonic()
        time.sleep(1.0)
        check("subscribers gone mid-message: connections cleaned up, the others still served",
              topic_status(st, names["image"][0]).get("subscribers") == 1
              and subs["image"][1].count_since(m0) >= 20,
              f"image subscribers {topic_status(st, names['image'][0]).get('subscribers')}")

        # 6. Shutdown: prompt, and the publications are unregistered.
        dt = pub.stop()
        check("shutdown is prompt (< 3 s)", dt < 3.0 and pub.proc.returncode == 0, f"{dt:.2f} s")
        pubs = {t: n for t, n in master.state()[2][0]}
        check("shutdown unregisters the publications", all("/uav1/uvdar_hps" not in pubs.get(t, [])
                                                            for t, _ in names.values()))
        with open(os.path.join(WORK, "publisher.err")) as f:
            for line in f:
                if "sink CPU" in line:
                    print("bench: " + line.strip().replace("ros_synthetic: ", ""), flush=True)
    finally:
        if pub.proc.poll() is None:
            pub.proc.kill()
        master.kill()
        try:
            rospy.signal_shutdown("done")
        except Exception:  # noqa: BLE001 - best effort at exit
            pass


def daemon_status(binary, sock):
    out = subprocess.run([binary, "status", "--json", "--control-socket", sock], capture_output=True,
                         text=True, timeout=10)
    if out.returncode != 0:
        return {}
    try:
        return json.loads(out.stdout)
    except ValueError:
        return {}


def wait_daemon(binary, sock, pred, timeout):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        st = daemon_status(binary, sock)
        if st and pred(st):
            return time.monotonic(), st
        time.sleep(0.1)
    return None, daemon_status(binary, sock)


def daemon(binary, out_dir):
    import rospy
    from std_msgs.msg import Float32
    from uvdar_core.msg import ImagePointsWithFloatStamped

    port = free_port()
    env = ros_env(port)
    os.environ.update(env)
    master = Master(port)
    sock = os.path.join(WORK, "control.sock")
    rec = os.path.join(out_dir, "rec")
    os.makedirs(rec, exist_ok=True)
    log = open(os.path.join(WORK, "daemon.log"), "w")
    proc = subprocess.Popen([binary, "run", "--twin", "--ros-master", f"http://127.0.0.1:{port}/",
                             "--uav-name", "uav4", "--control-socket", sock, "--recordings", rec],
                            env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        t, st = wait_daemon(binary, sock, lambda s: s.get("state") == "running" and s.get("ros"), 30)
        ros = st.get("ros") or {}
        check("daemon, no master: running, status.ros is connecting", t and ros.get("state") == "connecting"
              and "ros" in st.get("sinks", {}), json.dumps(ros.get("reason")))
        t_up = master.start()
        t, st = wait_daemon(binary, sock, lambda s: (s.get("ros") or {}).get("state") == "registered", 10)
        check("daemon: registered within 5 s of the master's start", t and t - t_up < 5, f"{(t or 0) - t_up:.2f} s")

        rospy.init_node("uvdar_ros_check_daemon", anonymous=True, disable_signals=True)
        names = {
            "blinkers": ("/uav4/uvdar/blinkers_seen", ImagePointsWithFloatStamped),
            "framerate": ("/uav4/uvdar/estimated_framerate", Float32),
            "markers": ("/uvdar_fpga/detector_node/markers", ImagePointsWithFloatStamped),
            "sun": ("/uvdar_fpga/detector_node/sun_pts", ImagePointsWithFloatStamped),
        }
        subs = {}
        for key, (topic, cls) in names.items():
            c = Counter()
            subs[key] = (rospy.Subscriber(topic, cls, c, queue_size=500), c)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10 and not all(c.msgs for _, c in subs.values()):
            time.sleep(0.05)
        check("daemon: typed subscriptions receive on every topic", all(c.msgs for _, c in subs.values()))
        for _, c in subs.values():
            with c.lock:
                c.msgs.clear()
                c.latency_ns.clear()
        subprocess.run([binary, "record", "start", "--out", rec, "--control-socket", sock], check=True,
                       capture_output=True, timeout=10)
        st_a = daemon_status(binary, sock)
        w0 = time.monotonic()
        time.sleep(6.0)
        w1 = time.monotonic()
        st_b = daemon_status(binary, sock)
        # The pipeline's own rate over the window: tells a slow machine from a slow sink.
        pipe = (st_b.get("frames", 0) - st_a.get("frames", 0)) / (w1 - w0)
        pipe_note = (f"; pipeline {pipe:.1f} frames/s, dropped_frames {st_a.get('dropped_frames')} -> "
                     f"{st_b.get('dropped_frames')}")
        subprocess.run([binary, "record", "stop", "--control-socket", sock], check=True, capture_output=True,
                       timeout=20)
        time.sleep(0.5)
        rates = {k: rate(c, w0 + 0.5, w1) for k, (_, c) in subs.items()}
        check("daemon rates: markers, sun_pts at 60 Hz (±5 %), blinkers and framerate at the result rate (60 Hz)",
              all(57 <= rates[k] <= 63 for k in names),
              " ".join(f"{k}={v:.1f}" for k, v in rates.items()) + pipe_note)
        check("daemon: every processed frame is published (markers rate = the pipeline's rate ±3 %)",
              pipe > 0 and abs(rates["markers"] - pipe) <= 0.03 * pipe, f"{rates['markers']:.1f} vs {pipe:.1f}")
        fr = sorted(m.data for m in subs["framerate"][1].msgs)
        med = fr[len(fr) // 2] if fr else 0
        check("daemon: estimated_framerate within 1 % of 60 (median)", abs(med - 60) <= 0.6,
              f"median {med:.2f}, min {fr[0] if fr else 0:.2f}, max {fr[-1] if fr else 0:.2f}" + pipe_note)
        lat = [x / 1e6 for x in subs["markers"][1].latency_ns]
        print(f"bench: detections interrupt -> rospy subscriber latency (markers, daemon on the twin): "
              f"p50 {pct(lat, 50):.2f} ms, p99 {pct(lat, 99):.2f} ms over {len(lat)} messages", flush=True)
        lat = [x / 1e6 for x in subs["blinkers"][1].latency_ns]
        print(f"bench: detections interrupt -> rospy subscriber latency (blinkers_seen, HT4D included): "
              f"p50 {pct(lat, 50):.2f} ms, p99 {pct(lat, 99):.2f} ms over {len(lat)} messages", flush=True)
        dump = {}
        for k in ("markers", "sun", "blinkers"):
            dump[k] = [{"stamp": m.stamp.to_nsec(), "w": m.image_width, "h": m.image_height,
                        "points": [[p.x, p.y, p.value] for p in m.points]} for m in subs[k][1].msgs]
        with open(os.path.join(out_dir, "ros.json"), "w") as f:
            json.dump(dump, f)

        # The master is killed and restarted while the pipeline runs.
        st0 = daemon_status(binary, sock)
        regs = st0["ros"]["registrations"]
        master.kill()
        t, st = wait_daemon(binary, sock, lambda s: s["ros"]["state"] == "connecting", 5)
        check("daemon, master killed: status.ros says connecting", t, json.dumps(st["ros"].get("reason")))
        t_up = master.start()
        t_reg = wait_registered(master, "/uav4/uvdar_hps", names["framerate"][0])
        check("daemon, master restarted: registered again within 5 s", t_reg and t_reg - t_up < 5,
              f"{(t_reg or float('nan')) - t_up:.2f} s")
        out = subprocess.run(["rostopic", "echo", "-n", "1", names["framerate"][0]], env=env,
                             capture_output=True, text=True, timeout=30)
        t_msg = time.monotonic()
        t, st = wait_daemon(binary, sock, lambda s: s["ros"]["registrations"] > regs, 5)
        check("daemon, master restarted: a new subscriber receives, status counts the registration",
              "data:" in out.stdout and t, f"{t_msg - t_up:.2f} s after the master's start, "
              f"registrations {st['ros']['registrations']}")
        st1 = daemon_status(binary, sock)
        check("daemon: the pipeline dropped no frame meanwhile", st1.get("dropped_frames") == st0.get("dropped_frames")
              and st1.get("state") == "running",
              f"dropped {st0.get('dropped_frames')} -> {st1.get('dropped_frames')}, {st1.get('state')}")
        print("bench: ros sink in the daemon: offer cost "
              f"{st1['ros']['offer_ns'] / max(1, st1['ros']['offers']) / 1000:.1f} µs per offer call (wall), "
              f"sinks.ros {json.dumps(st1.get('sinks', {}).get('ros'))}", flush=True)
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        proc.wait(15)
        check("daemon: stops promptly with the ROS sink", proc.returncode == 0 and time.monotonic() - t0 < 5,
              f"{time.monotonic() - t0:.2f} s, exit {proc.returncode}")
    finally:
        if proc.poll() is None:
            proc.kill()
        master.kill()


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    generate_classes()
    mode = sys.argv[1]
    try:
        if mode == "synthetic":
            synthetic(sys.argv[2])
        elif mode == "daemon" and len(sys.argv) > 3:
            daemon(sys.argv[2], sys.argv[3])
        else:
            print(f"unknown mode {mode}")
            return 2
    except Exception as e:  # noqa: BLE001 - reported as a failed check
        import traceback
        traceback.print_exc()
        check("the check ran to the end", False, repr(e))
    passed = sum(RESULTS)
    failed = len(RESULTS) - passed
    print(f"{passed} passed, {failed} failed", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)
