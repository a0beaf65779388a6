#!/usr/bin/env python3
# SPDX-License-Identifier: MIT OR Apache-2.0
"""Open every UVDAR recording in a directory with the official MCAP readers and check it.

For each FILE.mcap (with an optional FILE.json of expectations written by the Rust tests):
the file opens with `mcap.reader.make_reader` (chunk CRCs validated) and streams with the
non-seeking reader; every message of every channel decodes through `mcap_protobuf`'s
DecoderFactory from the schema stored in the file; schema names, encodings and the content of
each channel are checked; all messages of one frame share its log time.

Usage: check_recordings.py DIR   (prints `N passed, M failed`, exits 1 on any failure)
"""

import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

SCHEMAS = {
    "/camera/image": "foxglove.RawImage",
    "/uvdar/annotations": "foxglove.ImageAnnotations",
    "/uvdar/detections": "uvdar.Detections",
    "/uvdar/blinkers": "uvdar.Blinkers",
    "/uvdar/status": "uvdar.Status",
    "/twin/truth": "uvdar.TwinTruth",
    "/log": "foxglove.Log",
}
FRAME_TOPICS = {"/camera/image", "/uvdar/annotations", "/uvdar/blinkers", "/twin/truth"}


class Failure(Exception):
    pass


def need(cond, what):
    if not cond:
        raise Failure(what)


def ts_ns(ts):
    return ts.seconds * 1_000_000_000 + ts.nanos


def check_message(topic, log_time, msg, seen):
    if topic != "/uvdar/annotations" or msg.HasField("timestamp"):
        need(ts_ns(msg.timestamp) == log_time, f"{topic}: timestamp differs from log time")
    if topic == "/camera/image":
        need((msg.width, msg.height, msg.step) == (752, 480, 752), f"image size {msg.width}x{msg.height}")
        need(msg.encoding == "mono8", f"image encoding {msg.encoding!r}")
        need(len(msg.data) == 752 * 480, f"image data {len(msg.data)} bytes")
        need(msg.frame_id != "", "image frame_id empty")
    elif topic == "/uvdar/detections":
        for w in msg.words:
            need(w.x == w.raw & 0x7FFF and w.y == (w.raw >> 15) & 0x7FFF, f"word {w.raw:#x} decoded wrong")
            need(w.marker == bool(w.raw >> 30 & 1) and w.sun == bool(w.raw >> 31 & 1), f"word {w.raw:#x} flags")
        for p in list(msg.markers) + list(msg.sun_points):
            need(0 <= p.x < 752 and 0 <= p.y < 480, f"point ({p.x}, {p.y}) outside the image")
        seen["frames"].append(msg.frame)
        seen["detections"][log_time] = msg
    elif topic == "/uvdar/blinkers":
        for b in msg.blinkers:
            need(b.id >= -1, f"blinker id {b.id}")
            need(set(b.signal) <= {"0", "1"}, f"signal {b.signal!r}")
            need(b.source in ("visible", "hough"), f"source {b.source!r}")
        seen["blinkers"][log_time] = msg
    elif topic == "/uvdar/annotations":
        seen["annotations"][log_time] = msg
    elif topic == "/uvdar/status":
        need(msg.HasField("thresholds"), "status without thresholds")
    elif topic == "/twin/truth":
        for e in msg.emitters:
            need(e.id >= 0, f"emitter id {e.id}")
    elif topic == "/log":
        need(0 <= msg.level <= 5 and msg.message, "log level or message")


def check_frames(seen):
    frames = seen["frames"]
    need(all(b > a for a, b in zip(frames, frames[1:])), "frame numbers not increasing")
    det_times = set(seen["detections"])
    for topic, times in seen["times"].items():
        if topic in FRAME_TOPICS:
            need(times <= det_times, f"{topic} has log times without a frame's detections")
    for t, ann in seen["annotations"].items():
        det = seen["detections"].get(t)
        bl = seen["blinkers"].get(t)
        n_bl = len(bl.blinkers) if bl else 0
        if det is not None:
            want = len(det.markers) + len(det.sun_points) + n_bl
            need(len(ann.circles) == want, f"annotations at {t}: {len(ann.circles)} circles, want {want}")
        labels = [x.text for x in ann.texts]
        want_labels = [str(b.id) if b.id >= 0 else "?" for b in (bl.blinkers if bl else [])]
        need(labels == want_labels, f"annotations at {t}: labels {labels} != {want_labels}")


def check_file(path):
    expect = {}
    side = path.with_suffix(".json")
    if side.exists():
        expect = json.loads(side.read_text())
    seen = {"frames": [], "detections": {}, "blinkers": {}, "annotations": {}, "times": defaultdict(set)}
    counts = Counter()
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        need(reader.get_header().library.startswith("uvdar-record"), "header library")
        summary = reader.get_summary()
        need(summary is not None, "no summary section")
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            need(ch.message_encoding == "protobuf" and schema.encoding == "protobuf", f"{ch.topic}: encoding")
            need(SCHEMAS.get(ch.topic) == schema.name, f"{ch.topic}: schema {schema.name}")
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        need("uvdar" in meta and "daemon_version" in meta["uvdar"], "no uvdar metadata record")
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            seen["times"][channel.topic].add(message.log_time)
            check_message(channel.topic, message.log_time, decoded, seen)
    # The non-seeking reader validates every chunk CRC while streaming the whole file.
    with path.open("rb") as f:
        streamed = sum(1 for _ in NonSeekingReader(f, validate_crcs=True).iter_messages())
    need(streamed == sum(counts.values()), f"streamed {streamed} != indexed {sum(counts.values())}")
    check_frames(seen)
    frames = len(seen["frames"])
    if "frames" in expect:
        need(frames == expect["frames"], f"{frames} frames, want {expect['frames']}")
    if "frames_at_least" in expect:
        need(frames >= expect["frames_at_least"], f"{frames} frames, want >= {expect['frames_at_least']}")
    if "first_frame" in expect and frames:
        need(seen["frames"][0] == expect["first_frame"], f"first frame {seen['frames'][0]}")
    if "counts" in expect:
        need(dict(counts) == expect["counts"], f"counts {dict(counts)} != {expect['counts']}")
    if "logs" in expect:
        need(counts["/log"] == expect["logs"], f"{counts['/log']} log messages")
    if expect.get("blinkers_every_frame"):
        need(counts["/uvdar/blinkers"] == frames, "a frame without blinkers")
    return f"{frames} frames, " + ", ".join(f"{t} {n}" for t, n in sorted(counts.items()))


def main():
    if len(sys.argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    files = sorted(Path(sys.argv[1]).glob("*.mcap"))
    passed = failed = 0
    for path in files:
        try:
            what = check_file(path)
            print(f"ok    {path.name}: {what}")
            passed += 1
        except Exception as e:  # a reader exception is a failed file too
            print(f"FAIL  {path.name}: {type(e).__name__}: {e}")
            failed += 1
    if not files:
        print(f"no recordings in {sys.argv[1]}")
        failed += 1
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
