#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# kmod/: the module builds against Debian's armmp headers with W=1 and no warning (and against
# Debian 12's rt-armmp and Debian 13's 6.12 armmp headers, scripts/setup.d/21), sparse (C=2,
# every file checked) reports nothing, checkpatch --strict is clean, the armhf modpost kept the
# OF alias, and the uapi header compiles on its own for the host and for armhf user space.
set -uo pipefail
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}
LAB=${UVDAR_LAB:-$REPO/.lab}
K=$LAB/kmod-checks
mkdir -p "$K"
pass=0
fail=0
ok() { echo "ok: $*"; pass=$((pass + 1)); }
bad() { echo "FAIL: $*"; fail=$((fail + 1)); }

cd "$REPO/kmod" || exit 1
make clean > /dev/null 2>&1
# Kernel warnings look like "file:line:col: warning: ..."; modpost's like "WARNING: modpost: ...".
if make W=1 > "$K/build.log" 2>&1 && ! grep -qiE 'warning|error' "$K/build.log"; then
	ok "W=1 build, no warning"
else
	cat "$K/build.log"
	bad "W=1 build"
fi
if make W=1 C=2 > "$K/sparse.log" 2>&1 && grep -q 'CHECK' "$K/sparse.log" &&
	! grep -E '\.[ch]:[0-9]+:' "$K/sparse.log" | grep -q .; then
	ok "sparse (C=2) clean"
else
	cat "$K/sparse.log"
	bad "sparse (C=2)"
fi
cp=$LAB/linux-source-6.1/scripts/checkpatch.pl
if [ ! -f "$cp" ]; then
	bad "checkpatch.pl missing: run scripts/setup.d/30-linux-source.sh"
elif perl "$cp" --strict --no-tree --quiet -f uvdar_irq.c include/uapi/uvdar_irq.h Kbuild Makefile \
	> "$K/checkpatch.log" 2>&1; then
	ok "checkpatch --strict clean (uvdar_irq.c, uapi header, Kbuild, Makefile)"
else
	cat "$K/checkpatch.log"
	bad "checkpatch --strict"
fi
krel=$(cat "$LAB/kernel/release" 2>/dev/null)
mi=$(strings uvdar_irq.ko 2>/dev/null)
if grep -qx 'alias=of:N\*T\*Cuvdar,uvdar-irq' <<< "$mi" && grep -q "^vermagic=$krel SMP" <<< "$mi"; then
	ok "uvdar_irq.ko: OF alias present (armhf modpost) and vermagic $krel"
else
	bad "uvdar_irq.ko alias/vermagic"
fi
# The sizes the Rust mirror asserts must hold for 32-bit ARM EABI and x86-64 alike.
cat > "$K/hdr.c" <<'C'
#include <stddef.h>
#include "uvdar_irq.h"
_Static_assert(sizeof(struct uvdar_irq_event) == 24, "event");
_Static_assert(offsetof(struct uvdar_irq_event, timestamp_ns) == 16, "event.timestamp_ns");
_Static_assert(sizeof(struct uvdar_irq_line_info) == 32, "line_info");
_Static_assert(sizeof(struct uvdar_irq_device_info) == 16, "device_info");
_Static_assert(sizeof(struct uvdar_irq_counters) == 32, "counters");
_Static_assert(offsetof(struct uvdar_irq_counters, interrupts) == 8, "counters.interrupts");
_Static_assert(sizeof(struct uvdar_irq_window_info) == 48, "window_info");
_Static_assert(offsetof(struct uvdar_irq_window_info, phys) == 8, "window_info.phys");
int main(void) { return 0; }
C
for cc in gcc arm-linux-gnueabihf-gcc; do
	if $cc -std=c11 -Wall -Wextra -Werror -pedantic -I include/uapi -c -o "$K/hdr.o" "$K/hdr.c"; then
		ok "uapi header compiles alone with the layout the Rust mirror asserts ($cc, C11 -pedantic)"
	else
		bad "uapi header with $cc"
	fi
done
# The other two kernels of kmod/test/run: W=1 build without warning, their vermagic, the alias.
for k in rt 6.12; do
	kl=$LAB/kernel-$k
	if [ ! -f "$kl/kmake.conf" ]; then
		bad "kernel lab $kl missing: run scripts/setup.d/21-kernels-more.sh"
		continue
	fi
	krel=$(cat "$kl/release")
	make clean KLAB="$kl" > /dev/null 2>&1
	if make W=1 KLAB="$kl" > "$K/build-$k.log" 2>&1 && ! grep -qiE 'warning|error' "$K/build-$k.log" &&
		mi=$(strings uvdar_irq.ko) && grep -q "^vermagic=$krel SMP" <<< "$mi" &&
		grep -qx 'alias=of:N\*T\*Cuvdar,uvdar-irq' <<< "$mi"; then
		ok "W=1 build for $krel, no warning, vermagic and OF alias right"
	else
		cat "$K/build-$k.log"
		bad "build for $krel"
	fi
done
make clean KLAB="$LAB/kernel-6.12" > /dev/null 2>&1
make > /dev/null 2>&1 || bad "rebuild for $(cat "$LAB/kernel/release")"
if shellcheck test/run test/guest.sh test/checks.sh test/init "$REPO/scripts/setup.d/20-kernel.sh" \
	"$REPO/scripts/setup.d/21-kernels-more.sh" "$REPO/scripts/test.d/41-kmod-qemu.sh"; then
	ok "shellcheck clean (kmod/test scripts, 20-kernel.sh, 21-kernels-more.sh, 41-kmod-qemu.sh)"
else
	bad "shellcheck"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
