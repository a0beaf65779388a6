#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Measures the daemon (figures for docs/performance.md, daemon section); not a test step.
#
#  1. host, release: `demo --fast` and `demo` (60 FPS real time): frames, drops, HT4D and
#     interrupt-to-blinkers p50/p99, id recall/precision;
#  2. armv7 under qemu-arm: the daemon alone (`run --devroot`) against a host twin process at
#     60 FPS with recording on, peak RSS (`/usr/bin/time -f %M`, includes qemu-user's own
#     memory, given separately as the baseline of `uvdar-hps --version`).
#
#   scripts/measure-daemon.sh [SECONDS]       (default 20)
set -euo pipefail
# shellcheck source=scripts/lib.sh
. "$(dirname "$0")/lib.sh"
secs=${1:-20}
cd "$REPO"
host_target=${CARGO_TARGET_DIR:-$REPO/target}
arm_target=${ARM_TARGET_DIR:-$host_target}
# Fat LTO takes long on 2 cores and changes neither memory nor the shape of the figures much.
export CARGO_PROFILE_RELEASE_LTO=${CARGO_PROFILE_RELEASE_LTO:-false}
export CARGO_PROFILE_RELEASE_CODEGEN_UNITS=${CARGO_PROFILE_RELEASE_CODEGEN_UNITS:-16}
cargo build --release -p uvdar-hps
CARGO_TARGET_DIR=$arm_target cargo build --release -p uvdar-hps --target armv7-unknown-linux-gnueabihf
host="$host_target/release/uvdar-hps"
arm="$arm_target/armv7-unknown-linux-gnueabihf/release/uvdar-hps"
work=$(mktemp -d)
trap 'kill "${twin_pid:-0}" 2>/dev/null || true; rm -rf "$work"' EXIT

echo "== host demo --fast ($secs s of scene)"
"$host" demo --fast --seconds "$secs" --out "$work/fast"
echo "== host demo, 60 FPS real time ($secs s)"
"$host" demo --seconds "$secs" --out "$work/rt"

echo "== armv7 daemon under qemu-arm, host twin at 60 FPS, recording on ($secs s)"
qemu=(qemu-arm -L /usr/arm-linux-gnueabihf -E LD_LIBRARY_PATH=/usr/arm-linux-gnueabihf/lib)
base=$(/usr/bin/time -f %M "${qemu[@]}" "$arm" --version 2>&1 >/dev/null | tail -n 1)
"$host" twin --devroot "$work/dev" >"$work/twin.log" 2>&1 &
twin_pid=$!
for _ in $(seq 100); do [ -S "$work/dev/uvdar-irq.sock" ] && break; sleep 0.1; done
printf '[recording]\nautostart = true\n' >"$work/uvdar.toml"
/usr/bin/time -f %M -o "$work/rss" "${qemu[@]}" "$arm" run --devroot "$work/dev" \
	--config "$work/uvdar.toml" --control-socket "$work/c.sock" --recordings "$work/rec" \
	2>"$work/daemon.log" &
daemon_pid=$!
sleep "$secs"
"$host" status --control-socket "$work/c.sock" || true
# /usr/bin/time forwards nothing: signal the daemon (its child) directly.
pkill -TERM -P "$daemon_pid" || true
wait "$daemon_pid" || true
echo "qemu-arm baseline RSS (uvdar-hps --version): ${base} KiB"
echo "qemu-arm daemon peak RSS: $(cat "$work/rss") KiB"
ls -l "$work/rec"
