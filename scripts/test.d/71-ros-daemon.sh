#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# The daemon's ROS sink against real ROS 1: `uvdar-hps run --twin --ros-master URI` (release
# build, the real-time twin at 60 FPS) with no master first, then a real rosmaster (later killed
# and restarted), typed rospy subscribers, rates, estimated_framerate, interrupt -> subscriber
# latency; then the messages received are compared with the daemon's own MCAP recording of the
# same frames (official Python MCAP readers, lab venv). About 40 s once built.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
cd "$ROOT"
mkdir -p "$LAB"
[[ -x $LAB/venv/bin/python ]] || bash scripts/setup.d/40-python-venv.sh
if ! command -v rosmaster >/dev/null 2>&1; then
    echo "71-ros-daemon: rosmaster is missing (scripts/setup installs ROS 1)"
    echo "0 passed, 1 failed"
    exit 1
fi
# The release build is the one 13-release-demo-soak makes (a no-op after it).
if ! cargo build --locked -q --release -p uvdar-hps >"$LAB/ros-daemon-build.log" 2>&1; then
    tail -n 40 "$LAB/ros-daemon-build.log"
    echo "71-ros-daemon: building uvdar-hps failed"
    echo "0 passed, 1 failed"
    exit 1
fi
target=$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')
out=$LAB/ros-daemon
rm -rf "$out"
mkdir -p "$out"
rc=0
/usr/bin/python3 ros/test/check_ros.py daemon "$target/release/uvdar-hps" "$out" | tee "$out/live.log" || rc=1
if [[ -f $out/ros.json ]]; then
    "$LAB/venv/bin/python" ros/test/compare_mcap.py "$out" | tee "$out/compare.log" || rc=1
fi
# One summary line over both parts.
logs=("$out/live.log")
[[ -f $out/compare.log ]] && logs+=("$out/compare.log")
awk '/^[0-9]+ passed, [0-9]+ failed/ {p += $1; f += $3} END {printf "%d passed, %d failed\n", p, f + 0}' "${logs[@]}"
exit $rc
