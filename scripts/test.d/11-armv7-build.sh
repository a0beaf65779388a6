#!/usr/bin/env bash
# The board binary: release build for the Cortex-A9 (armv7-unknown-linux-gnueabihf).
set -euo pipefail
cd "$REPO"
cargo build --release --locked --target armv7-unknown-linux-gnueabihf -p uvdar-hps
bin=target/armv7-unknown-linux-gnueabihf/release/uvdar-hps
desc=$(file -b "$bin")
echo "$bin: $desc"
case "$desc" in
*"ELF 32-bit LSB"*"ARM, EABI5"*) echo "ok: ARM EABI5 executable ($(stat -c %s "$bin") bytes)" ;;
*) echo "FAIL: not an ARM EABI5 executable"; exit 1 ;;
esac
# The board binary runs under qemu-arm (the same ELF, emulated; the same -L/-E as the cargo
# runner in .cargo/config.toml, see the libc trap there).
qemu-arm -L /usr/arm-linux-gnueabihf -E LD_LIBRARY_PATH=/usr/arm-linux-gnueabihf/lib "$bin" --version
