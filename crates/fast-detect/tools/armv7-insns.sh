#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Guest instructions per frame of the FAST detector built for armv7 (the DE10-Nano's ISA),
# counted under qemu-arm with the insn-marks TCG plugin (built by scripts/setup.d/50-insn-plugin.sh).
# The benchmark brackets 10 detect calls per vector with marker syscalls (`--marks`).
# Usage: crates/fast-detect/tools/armv7-insns.sh   (set CARGO_TARGET_DIR as usual)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
PLUGIN=$LAB/insn-plugin/libinsn-marks.so
[[ -f $PLUGIN ]] || { echo "missing $PLUGIN: run scripts/setup.d/50-insn-plugin.sh" >&2; exit 1; }
cd "$ROOT"
bin=$(cargo bench -p fast-detect --bench detect --target armv7-unknown-linux-gnueabihf --no-run \
    --message-format=json 2>/dev/null | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -1)
[[ -x $bin ]] || { echo "armv7 benchmark build failed" >&2; exit 1; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT
guest_env=(-E LD_LIBRARY_PATH=/usr/arm-linux-gnueabihf/lib)
[[ -n ${UVDAR_VECTORS:-} ]] && guest_env+=(-E "UVDAR_VECTORS=$UVDAR_VECTORS")
# env -i: glibc start-up work depends on the environment (qemu-lab §8), so keep it fixed.
names=$(env -i /usr/bin/qemu-arm -L /usr/arm-linux-gnueabihf "${guest_env[@]}" \
    -plugin "$PLUGIN" -d plugin -D "$log" "$bin" --marks 1 | awk 'NR > 2 { print $1 }')
echo "armv7 guest instructions per detect call (mean of 10 calls)"
paste <(echo "$names") <(awk '/^mark/ { m[$2] = $3 } END { for (i = 0; i in m; i += 2)
    printf "%.2f M\n", (m[i + 1] - m[i]) / 10 / 1e6 }' "$log") | column -t
