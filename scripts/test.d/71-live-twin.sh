#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# The live view end to end (tests/live/twin_e2e.py): the release daemon on the twin with a
# recording and `--live`, 4 real clients for 20 s (the @foxglove/ws-protocol node client and 3
# Python foxglove.sdk.v1 clients) plus a refused 5th and misbehaving connections. The blinkers
# every client received must equal the simultaneous recording's, the daemon must keep 60 FPS
# with 0 drops, and its RSS stay bounded. About 40 s once built (13-release-demo-soak builds
# the same release binary).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
cd "$ROOT"
bash scripts/setup.d/40-python-venv.sh >/dev/null
bash scripts/setup.d/45-live-node.sh >/dev/null
cp tests/live/v1_client.mjs "$LAB/live-node/"
if ! cargo build -q --locked --release -p uvdar-hps >"$LAB/live-twin-build.log" 2>&1; then
    tail -n 30 "$LAB/live-twin-build.log"
    echo "71-live-twin: build failed"
    echo "0 passed, 1 failed"
    exit 1
fi
bin=$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/release/uvdar-hps
work=$LAB/live-twin
rm -rf "$work"
"$LAB/venv/bin/python" tests/live/twin_e2e.py "$bin" "$LAB/live-node" "$work" 20
