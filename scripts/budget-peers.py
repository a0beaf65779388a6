# SPDX-License-Identifier: MIT OR Apache-2.0
"""The peers of scripts/measure-board-budget (issues 15, 16, 20): real consumers attached to the
measured daemon, outside the counted process.

    budget-peers.py ros MASTER_URI UAV_NAME OUT.json
        Debian's /usr/bin/python3: a rospy node with typed subscribers (genpy classes generated
        from ros/msg, as ros/test/check_ros.py does) on blinkers_seen, estimated_framerate,
        markers and sun_pts.
    budget-peers.py live URL OUT.json
        the lab venv's python: one Foxglove WebSocket client offering foxglove.sdk.v1 that
        subscribes to every advertised channel (/camera/image included) and decodes every
        message with the advertised schemas (tests/live/sdk_client.py's Reader).

Both run until SIGTERM, then write the messages received per topic to OUT.json.
"""

import json
import os
import signal
import sys
import threading

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)

stop = threading.Event()
signal.signal(signal.SIGTERM, lambda *_: stop.set())
signal.signal(signal.SIGINT, lambda *_: stop.set())


def write(path, counts, extra=None):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump({"counts": counts, **(extra or {})}, f, sort_keys=True)
    os.replace(tmp, path)


def ros(master_uri, uav, out):
    sys.path.insert(0, os.path.join(REPO, "ros", "test"))
    import check_ros  # noqa: E402 - genpy class generation, one definition

    check_ros.generate_classes()
    os.environ.update(ROS_MASTER_URI=master_uri, ROS_IP="127.0.0.1",
                      ROS_HOME=os.path.join(check_ros.WORK, "roshome"),
                      ROS_LOG_DIR=os.path.join(check_ros.WORK, "roslog"))
    os.environ.pop("ROS_HOSTNAME", None)
    import rospy
    from std_msgs.msg import Float32
    from uvdar_core.msg import ImagePointsWithFloatStamped

    rospy.init_node("uvdar_budget_peer", anonymous=True, disable_signals=True)
    topics = {
        f"/{uav}/uvdar/blinkers_seen": ImagePointsWithFloatStamped,
        f"/{uav}/uvdar/estimated_framerate": Float32,
        "/uvdar_fpga/detector_node/markers": ImagePointsWithFloatStamped,
        "/uvdar_fpga/detector_node/sun_pts": ImagePointsWithFloatStamped,
    }
    counts = {t: 0 for t in topics}
    lock = threading.Lock()

    def counter(topic):
        def cb(_msg):
            with lock:
                counts[topic] += 1
        return cb

    subs = [rospy.Subscriber(t, cls, counter(t), queue_size=100) for t, cls in topics.items()]
    while not stop.wait(1.0):
        with lock:
            write(out, dict(counts))
    for s in subs:
        s.unregister()
    with lock:
        write(out, dict(counts))
    rospy.signal_shutdown("done")


def live(url, out):
    sys.path.insert(0, os.path.join(REPO, "tests", "live"))
    import sdk_client  # noqa: E402 - the live view's test client, one definition

    check = sdk_client.Checks("budget-live-peer")
    reader = sdk_client.Reader(url, check, synthetic=False, label="budget")
    reader.thread.start()
    while not stop.wait(1.0):
        write(out, dict(reader.counts), {"subprotocol": reader.protocol, "error": reader.error})
        if reader.error:
            break
    reader.stop.set()
    reader.thread.join(timeout=5)
    write(out, dict(reader.counts), {"subprotocol": reader.protocol, "error": reader.error,
                                     "failures": check.failures[:10]})


def main():
    if len(sys.argv) == 5 and sys.argv[1] == "ros":
        ros(sys.argv[2], sys.argv[3], sys.argv[4])
    elif len(sys.argv) == 4 and sys.argv[1] == "live":
        live(sys.argv[2], sys.argv[3])
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main()
