#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# A bounded coverage-guided fuzzing run (libFuzzer) of every outside-facing parser target in
# fuzz/ (docs/fuzzing.md): 6 s each for the six targets, under a minute in all after the build
# (the build itself takes about 8 CPU-minutes from scratch). A target that
# crashes, leaks past its limits or times out fails the step (its input is kept in
# .lab/fuzz/artifacts/TARGET/).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
cd "$ROOT"
SECS=${UVDAR_FUZZ_SECONDS:-6}
if ! rustup toolchain list | grep -q '^nightly'; then
    bash scripts/setup.d/60-nightly-fuzz.sh
fi
mkdir -p "$LAB/fuzz"
if ! scripts/fuzz build >"$LAB/fuzz/build.log" 2>&1; then
    tail -n 30 "$LAB/fuzz/build.log"
    echo "0 passed, 1 failed"
    exit 1
fi
pass=0 fail=0
for t in control_request config mcap_reader dma_disasm png_frame replay_stream; do
    log=$LAB/fuzz/$t.log
    if scripts/fuzz run "$t" "$SECS" >"$log" 2>&1; then
        runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
        echo "fuzz $t: ok ($runs runs in ${SECS}s)"
        pass=$((pass + 1))
    else
        grep -E 'panicked|ERROR|SUMMARY|Test unit written' "$log" | head -n 10
        echo "fuzz $t: FAILED (see $log)"
        fail=$((fail + 1))
    fi
done
echo "$pass passed, $fail failed"
((fail == 0))
