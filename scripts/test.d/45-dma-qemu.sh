#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# dma330 against QEMU's PL330 (-M xilinx-zynq-a9) and `uvdar-hps selftest` in that guest;
# see tests/qemu/run-dma and docs/dma-proof.md. Warm: about 1.5 min on 2 cores; the first run
# also cross-builds uvdar-hps for armv7 (reuses CARGO_TARGET_DIR when the caller sets one).
set -uo pipefail
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}
exec "$REPO/tests/qemu/run-dma"
