#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# The live view (crates/uvdar-live) with real clients (docs/live-view.md):
#  1. the @foxglove/ws-protocol client under node (foxglove.websocket.v1) and a Python
#     `websockets` client offering only foxglove.sdk.v1, at once, against live_synth (synthetic
#     frames at 60 FPS): both decode every message with the advertised schemas and check it; the
#     run prints bytes/s per client at the defaults and the server's CPU per frame (of this debug
#     build, which the host tests have built already; docs/live-view.md has release figures);
#  2. the robustness suite (tests/live/sdk_client.py suite): 4 clients and a refused 5th, a
#     client that stops reading, bad subprotocols, garbage, oversize and cut frames.
# About a minute on 2 cores once built.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
cd "$ROOT"
bash scripts/setup.d/40-python-venv.sh >/dev/null
bash scripts/setup.d/45-live-node.sh >/dev/null
PY=$LAB/venv/bin/python
NODE_DIR=$LAB/live-node
cp tests/live/v1_client.mjs "$NODE_DIR/"

fail() {
    echo "70-live: $*"
    echo "0 passed, 1 failed"
    exit 1
}
cargo build -q --locked -p uvdar-live --example live_synth >"$LAB/live-build.log" 2>&1 ||
    { tail -n 30 "$LAB/live-build.log"; fail "build failed"; }
bin=$(cargo metadata --format-version 1 --no-deps | "$PY" -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/debug/examples/live_synth

pass=0 failed=0
# add_counts LOG: adds a client's final `N passed, M failed` line to the totals.
add_counts() {
    local line
    line=$(grep -E '[0-9]+ passed, [0-9]+ failed' "$1" | tail -n 1 || true)
    if [[ -z $line ]]; then
        tail -n 20 "$1"
        failed=$((failed + 1))
        return
    fi
    grep -E '^(FAIL|\{)' "$1" | head -n 20 || true
    echo "$line"
    pass=$((pass + $(sed -E 's/.* ([0-9]+) passed.*/\1/' <<<"$line")))
    failed=$((failed + $(sed -E 's/.* ([0-9]+) failed.*/\1/' <<<"$line")))
}

# 1. Both clients at once (they outlast the server, so its final figures include them).
"$bin" --seconds 8 >"$LAB/live-synth.log" 2>&1 &
synth=$!
for _ in $(seq 50); do
    grep -q '^listening ' "$LAB/live-synth.log" && break
    sleep 0.1
done
addr=$(sed -n 's/^listening //p' "$LAB/live-synth.log")
[[ -n $addr ]] || { kill "$synth" 2>/dev/null; fail "live_synth did not start"; }
(cd "$NODE_DIR" && node v1_client.mjs "ws://$addr" 10 synthetic) >"$LAB/live-node.log" 2>&1 &
node_pid=$!
"$PY" tests/live/sdk_client.py check "ws://$addr" 10 synthetic >"$LAB/live-sdk.log" 2>&1 || true
wait "$node_pid" || true
wait "$synth" || failed=$((failed + 1))
add_counts "$LAB/live-node.log"
add_counts "$LAB/live-sdk.log"
grep '^figure' "$LAB/live-synth.log" || failed=$((failed + 1))

# 2. The suite.
"$PY" tests/live/sdk_client.py suite "$bin" >"$LAB/live-suite.log" 2>&1 || true
grep -E '^reader|^figure' "$LAB/live-suite.log" || true
add_counts "$LAB/live-suite.log"

echo "70-live: $pass passed, $failed failed"
((failed == 0))
