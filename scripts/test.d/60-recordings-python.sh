#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Recordings checked with the official Python MCAP readers (tests/python/check_recordings.py):
# every recording the uvdar-record tests make (kept with their expectations through
# UVDAR_KEEP_RECORDINGS), one repaired by `uvdar-hps review recover`, and one written by the
# daemon in `uvdar-hps demo` (twin + daemon + recorder). About a minute on 2 cores.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
cd "$ROOT"
[[ -x $LAB/venv/bin/python ]] || bash scripts/setup.d/40-python-venv.sh

out=$LAB/recordings-python
rm -rf "$out"
mkdir -p "$out"

# 1. The Rust tests' recordings (plain lz4/zstd/none, floor stop, cut + recovered, SIGKILL +
#    recovered, HT4D rerun).
# (Their pass/fail counts belong to 10-host-tests; only a failure is shown here.)
if ! UVDAR_KEEP_RECORDINGS=$out cargo test -q --locked -p uvdar-record --tests >"$LAB/keep-recordings.log" 2>&1; then
    grep -vE '^test result' "$LAB/keep-recordings.log" | tail -n 40
    echo "60-recordings-python: the uvdar-record tests failed"
    echo "0 passed, 1 failed"
    exit 1
fi
n=$(find "$out" -name '*.mcap' | wc -l)
if ((n < 7)); then
    echo "60-recordings-python: the uvdar-record tests kept only $n recordings"
    echo "0 passed, 1 failed"
    exit 1
fi

# run_logged WHAT CMD...: runs CMD with its output in $LAB/<WHAT>.log; on failure shows the
# log's end and the exit code, so a panic or a build error is visible in the step's output.
run_logged() {
    local what=$1 rc=0
    shift
    RUST_BACKTRACE=1 "$@" >"$LAB/$what.log" 2>&1 || rc=$?
    if ((rc != 0)); then
        tail -n 40 "$LAB/$what.log"
        echo "60-recordings-python: $what failed (exit $rc): $*"
        echo "0 passed, 1 failed"
        exit 1
    fi
    tail -n 3 "$LAB/$what.log"
}

# 2. A file cut at 60 % and repaired by the CLI.
run_logged build-uvdar-hps cargo build --locked -p uvdar-hps
bin=$(cargo metadata --format-version 1 --no-deps | python3 -c 'import json,sys; print(json.load(sys.stdin)["target_directory"])')/debug/uvdar-hps
size=$(stat -c %s "$out/handle_lz4.mcap")
head -c $((size * 6 / 10)) "$out/handle_lz4.mcap" >"$LAB/cut.mcap.tmp"
run_logged review-recover "$bin" review recover "$LAB/cut.mcap.tmp" "$out/cli_recovered.mcap"
echo '{"frames_at_least": 1, "first_frame": 0}' >"$out/cli_recovered.json"
rm -f "$LAB/cut.mcap.tmp"

# 3. The daemon's own recording (twin scene, 2 s).
if "$bin" demo --help >/dev/null 2>&1; then
    rm -rf "$LAB/demo-rec"
    run_logged demo "$bin" demo --seconds 2 --fast --out "$LAB/demo-rec"
    for f in "$LAB"/demo-rec/*.mcap; do cp "$f" "$out/demo_$(basename "$f")"; done
    echo '{"frames_at_least": 100}' >"$out/demo_expect.json"
    for f in "$out"/demo_*.mcap; do cp "$out/demo_expect.json" "${f%.mcap}.json"; done
    rm -f "$out/demo_expect.json"
else
    echo "60-recordings-python: this build has no \`demo\` subcommand; daemon recording not checked"
fi

"$LAB/venv/bin/python" tests/python/check_recordings.py "$out"
