#!/usr/bin/env bash
# Library tests of the board-side crates built for armv7 and run under qemu-arm (runner in
# .cargo/config.toml). ht4d's vector run on armv7 is its own step (30-ht4d-armv7).
set -euo pipefail
cd "$REPO"
cargo test --locked --target armv7-unknown-linux-gnueabihf \
	-p fpga-regs -p dma330 -p fast-detect -p uvdar-irq
