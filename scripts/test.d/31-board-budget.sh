#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Short run of scripts/measure-board-budget (issue 20): the armv7 daemon under qemu-arm with
# the instruction-counting plugin against a host twin, with every sink on and a rospy subscriber
# and a live-view client attached (exact per-frame windows at the daemon's getppid marker),
# 120 frames at 10 FPS, on the release
# builds of steps 11 and 30 (--quick: default armv7 target CPU; the full measurement with the
# image's -C target-cpu=cortex-a9 build is `scripts/measure-board-budget`, not run here).
# The figures are printed, not asserted: the step fails only if the run fails or does not
# end with the budget line. Budget: ≈ 1 min once steps 11 and 30 have built.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
log=$(mktemp)
trap 'rm -f "$log"' EXIT
pass=0 fail=0
if "$ROOT/scripts/measure-board-budget" --quick --frames 120 --warmup 10 --fps 10 | tee "$log" &&
	tail -n 1 "$log" | grep -Eq '^budget: median [0-9.]+ M, p99 [0-9.]+ M instructions/frame; ht4d p99 [0-9.]+ M; rss [0-9.]+ MiB$'; then
	echo "ok: board budget (short run)"
	pass=1
else
	echo "FAIL: board budget (short run)"
	fail=1
fi
echo "$pass passed, $fail failed"
[[ $fail -eq 0 ]]
