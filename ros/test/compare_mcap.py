#!/usr/bin/env python3
# SPDX-License-Identifier: MIT OR Apache-2.0
"""The daemon's ROS messages against its own recording, read with the official MCAP readers.

    compare_mcap.py OUT     OUT/ros.json (check_ros.py daemon) and OUT/rec/*.mcap

For every frame recorded while the subscriber listened: the markers message has the recording's
/uvdar/detections markers and the blinkers_seen message its /uvdar/blinkers (positions, and
value = id, -2 when unmatched); stamps equal the recording's log times. Runs in the lab venv
(mcap, mcap-protobuf-support). Prints `N passed, M failed` last.
"""

import glob
import json
import os
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append(bool(ok))
    print(("ok   " if ok else "FAIL ") + name + (f": {detail}" if detail else ""), flush=True)


def main():
    out = sys.argv[1]
    ros = json.load(open(os.path.join(out, "ros.json")))
    det, bl = {}, {}
    files = sorted(glob.glob(os.path.join(out, "rec", "*.mcap")))
    check("the daemon recorded", files, out)
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages(topics=["/uvdar/detections", "/uvdar/blinkers"]):
                if channel.topic == "/uvdar/detections":
                    det[message.log_time] = ([(p.x, p.y) for p in msg.markers], [(p.x, p.y) for p in msg.sun_points])
                else:
                    bl[message.log_time] = [(b.x, b.y, float(b.id) if b.id >= 0 else -2.0) for b in msg.blinkers]
    for key, table, pick in (("markers", det, 0), ("sun", det, 1), ("blinkers", bl, None)):
        msgs = {m["stamp"]: m for m in ros[key]}
        # The frames recorded while the subscriber was listening.
        if not msgs or not table:
            check(f"{key}: messages and recorded frames", False, f"{len(msgs)} messages, {len(table)} frames")
            continue
        # The frames both recorded and received (the subscriber listened before the recording
        # started and after it stopped).
        lo, hi = max(min(msgs), min(table)), min(max(msgs), max(table))
        rec_times = [t for t in table if lo <= t <= hi]
        missing = [t for t in rec_times if t not in msgs]
        extra = [t for t in msgs if lo <= t <= hi and t not in table]
        check(f"{key}: every recorded frame has its ROS message with the same stamp",
              rec_times and not missing and not extra,
              f"{len(rec_times)} frames, {len(missing)} missing, {len(extra)} not in the recording")
        wrong = 0
        for t in rec_times:
            m = msgs.get(t)
            if m is None:
                continue
            want = table[t] if pick is None else [(x, y, 1.0) for x, y in table[t][pick]]
            got = [tuple(p) for p in m["points"]]
            if pick is None:
                got = [(p[0], p[1], p[2]) for p in got]
            if [tuple(map(float, w)) for w in want] != got or (m["w"], m["h"]) != (752, 480):
                wrong += 1
        check(f"{key}: positions and values equal the recording's", rec_times and wrong == 0,
              f"{wrong} of {len(rec_times)} differ")
    ids = sum(1 for m in ros["blinkers"] for p in m["points"] if p[2] >= 0)
    check("blinkers carry identified ids", ids > 0, f"{ids} identified points")
    passed = sum(RESULTS)
    print(f"{passed} passed, {len(RESULTS) - passed} failed")
    return 0 if passed == len(RESULTS) else 1


if __name__ == "__main__":
    sys.exit(main())
