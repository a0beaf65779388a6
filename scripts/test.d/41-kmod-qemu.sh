#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# uvdar_irq in real kernels, each under qemu-system-arm -M virt and -M vexpress-a9 (kmod/test/run):
# Debian 12's 6.1 armmp, Debian 12's 6.1 rt-armmp (PREEMPT_RT) and Debian 13's 6.12 armmp, one
# after the other (2 cores: running them in parallel would only stretch each guest). The same
# checks run on all three; only the storm case is shorter on rt and 6.12 (10 000 injections
# instead of 100 000; on rt the threaded handler makes 100 000 take ~70 s under TCG).
# About 1.5 min for armmp, +~3.5 min for the other two. Prints each kernel's count, then the sum.
set -uo pipefail
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}
pass=0
fail=0
summary=()
for k in armmp rt 6.12; do
	out=$("$REPO/kmod/test/run" --kernel "$k" 2>&1)
	echo "$out"
	line=$(grep -E '^[0-9]+ passed, [0-9]+ failed$' <<<"$out" | tail -n1)
	if [ -z "$line" ]; then
		echo "FAIL: kmod/test/run --kernel $k printed no result"
		fail=$((fail + 1))
		summary+=("$k: no result")
		continue
	fi
	p=${line%% passed*}
	f=${line#*, }
	f=${f%% failed}
	pass=$((pass + p))
	fail=$((fail + f))
	summary+=("$k: $p passed, $f failed")
done
for s in "${summary[@]}"; do echo "kmod-qemu kernel $s"; done
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
