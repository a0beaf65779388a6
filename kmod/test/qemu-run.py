#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-2.0
"""Run one QEMU guest for kmod/test/run: stream its console to a log, answer the guest's
"QMP-PULSE N" requests by sending N QMP system_powerdown commands (QEMU's virt board then
pulses PL061 line 3 for 100 ms each), enforce a timeout, and exit with QEMU's status (the
guest's own status, passed through semihosting)."""

import argparse
import json
import socket
import subprocess
import sys
import threading
import time


def qmp_pulses(path, count, gap):
    """Connect to QEMU's QMP socket and send `count` system_powerdown commands."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    f = s.makefile("rw")
    f.readline()  # greeting
    for cmd in [{"execute": "qmp_capabilities"}] + [{"execute": "system_powerdown"}] * count:
        f.write(json.dumps(cmd) + "\n")
        f.flush()
        # Skip asynchronous events until the command's own answer.
        while True:
            reply = json.loads(f.readline())
            if "return" in reply or "error" in reply:
                break
        if "error" in reply:
            raise RuntimeError(f"QMP {cmd['execute']}: {reply['error']}")
        if cmd["execute"] == "system_powerdown":
            time.sleep(gap)
    s.close()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", required=True)
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--qmp", help="QMP unix socket path (also add -qmp to the command)")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    cmd = a.cmd[1:] if a.cmd and a.cmd[0] == "--" else a.cmd
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    timer = threading.Timer(a.timeout, proc.kill)
    timer.start()
    with open(a.log, "w", encoding="utf-8", errors="replace") as log:
        for raw in proc.stdout:
            line = raw.decode("utf-8", "replace").replace("\r", "")
            log.write(f"[{time.monotonic() - start:7.2f}] {line}")
            log.flush()
            if line.startswith("QMP-PULSE ") and a.qmp:
                n = int(line.split()[1])
                threading.Thread(target=qmp_pulses, args=(a.qmp, n, 0.4), daemon=True).start()
    rc = proc.wait()
    timed_out = not timer.is_alive() and rc < 0
    timer.cancel()
    if timed_out:
        print(f"qemu-run: killed after the {a.timeout:.0f} s timeout")
        rc = 124
    elif rc < 0:
        print(f"qemu-run: QEMU died of signal {-rc}")
        rc = 128 - rc
    print(f"qemu-run: exit {rc} after {time.monotonic() - start:.1f} s")
    sys.exit(rc)


if __name__ == "__main__":
    main()
