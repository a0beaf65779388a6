#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# HT4D on armv7 under qemu-arm (release build, the runner of .cargo/config.toml):
#  - unit tests, mask dumps, and every shared vector scene exact with the production engine
#    (all frames, diagnostics included);
#  - the slow reference engine on the first HT4D_REFERENCE_FRAMES frames of every scene;
#  - if the insn plugins were built (scripts/setup.d/50-insn-plugin.sh), the guest instruction
#    count per result computation on s06_stress30 (printed; docs/performance.md).
# Budget: well under 4 minutes on 2 cores once the toolchain is installed.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
TARGET=armv7-unknown-linux-gnueabihf
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$ROOT/target}
export HT4D_REFERENCE_FRAMES=${HT4D_REFERENCE_FRAMES:-12}
cd "$ROOT"

pass=0 fail=0
step() { # step <name> <command...>
    local name=$1
    shift
    if "$@"; then
        echo "ok: $name"
        pass=$((pass + 1))
    else
        echo "FAIL: $name"
        fail=$((fail + 1))
    fi
}

step "ht4d armv7 tests (lib, masks, vectors)" \
    cargo test -q --release --target "$TARGET" -p ht4d --lib --test masks --test vectors

plugin=$LAB/insn-plugin/libinsn-marks.so
if [[ -f $plugin ]]; then
    count_insns() {
        cargo build -q --release --target "$TARGET" -p ht4d --example insn_probe || return 1
        local log
        log=$(mktemp)
        # env -i: the environment changes glibc start-up and thus the counts (qemu-lab §8).
        env -i qemu-arm -L /usr/arm-linux-gnueabihf -E LD_LIBRARY_PATH=/usr/arm-linux-gnueabihf/lib \
            -plugin "$plugin" -d plugin -D "$log" \
            "$CARGO_TARGET_DIR/$TARGET/release/examples/insn_probe" s06_stress30 fast || return 1
        # Marks come in pairs around each computation; nearest-rank median and p99.
        local rc=0
        awk '/^mark /{m[n++]=$3} END{for(i=0;i+1<n;i+=2) print m[i+1]-m[i]}' "$log" | sort -n |
            awk '{d[++k]=$1} END{
                if (k == 0) exit 1;
                med = d[int((k + 1) / 2)]; p = int(0.99 * k); if (p < 0.99 * k) p++;
                printf "insn: s06_stress30 fast engine, %d computations: median %.2f M, p99 %.2f M instructions\n", k, med / 1e6, d[p] / 1e6
            }' || rc=1
        rm -f "$log"
        return $rc
    }
    step "ht4d armv7 instruction count (s06_stress30)" count_insns
else
    echo "skip: insn plugin not built ($plugin); run scripts/setup.d/50-insn-plugin.sh"
fi

echo "$pass passed, $fail failed"
[[ $fail -eq 0 ]]
