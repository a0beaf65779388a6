#!/bin/sh
# SPDX-License-Identifier: GPL-2.0
#
# Check helpers of the guest test scripts (kmod/test/guest.sh, tests/qemu/guest.sh), installed
# as /lib/checks.sh of each initramfs. Each check prints "ok: ..." or "FAIL: ..." and counts
# failures in $fails.
fails=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
# t DESC CMD...: a check that passes when CMD succeeds.
t() {
	desc=$1
	shift
	if "$@"; then ok "$desc"; else bad "$desc"; fi
}
