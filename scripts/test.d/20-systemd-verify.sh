#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Checks the files in systemd/: `systemd-analyze verify` on the unit (any warning fails: verify
# exits 0 on unknown keys), and the sysusers/tmpfiles files applied to a scratch root.
set -uo pipefail
# shellcheck source=scripts/lib.sh
. "$(dirname "$0")/../lib.sh"
cd "$REPO" || exit 1
pass=0 fail=0
ok() { echo "ok: $1"; pass=$((pass + 1)); }
bad() { echo "FAILED: $1"; fail=$((fail + 1)); }

if ! command -v systemd-analyze >/dev/null 2>&1; then
	echo "systemd-analyze not available (scripts/setup installs it)"
	echo "0 passed, 1 failed"
	exit 1
fi
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT

# verify resolves ExecStart: point it at an executable that exists here.
sed 's#^ExecStart=/usr/bin/uvdar-hps #ExecStart=/bin/true #' systemd/uvdar-hps.service \
	>"$scratch/uvdar-hps.service"
if out=$(systemd-analyze verify "$scratch/uvdar-hps.service" 2>&1) && [ -z "$out" ]; then
	ok "systemd-analyze verify uvdar-hps.service"
else
	echo "$out"
	bad "systemd-analyze verify uvdar-hps.service"
fi
# The properties the issue asks for are really there.
for want in '^Type=notify$' '^WatchdogSec=' '^DeviceAllow=/dev/uvdar-irq' '^DeviceAllow=/dev/udmabuf0' \
	'^DeviceAllow=/dev/mem' '^RuntimeDirectory=uvdar$'; do
	if grep -qE "$want" systemd/uvdar-hps.service; then ok "unit has $want"; else bad "unit lacks $want"; fi
done
if grep -qE '^PrivateDevices=yes' systemd/uvdar-hps.service; then
	bad "unit must not use PrivateDevices=yes (hides /dev/mem)"
else
	ok "no PrivateDevices"
fi

root="$scratch/root"
mkdir -p "$root/etc" "$root/usr/lib/sysusers.d" "$root/usr/lib/tmpfiles.d" "$root/dev"
: >"$root/etc/passwd"
: >"$root/etc/group"
# With --root, the tools read their configuration from inside the root: install it as a package would.
cp systemd/uvdar-hps.sysusers "$root/usr/lib/sysusers.d/uvdar-hps.conf"
cp systemd/uvdar-hps.tmpfiles "$root/usr/lib/tmpfiles.d/uvdar-hps.conf"
if out=$(systemd-sysusers --root="$root" 2>&1) &&
	grep -q '^uvdar:' "$root/etc/passwd" && grep -q '^i2c:.*uvdar' "$root/etc/group"; then
	ok "sysusers creates uvdar and adds it to i2c"
else
	echo "$out"
	bad "systemd-sysusers uvdar-hps.sysusers"
fi
if out=$(systemd-tmpfiles --root="$root" --create 2>&1) &&
	[ -d "$root/var/lib/uvdar/recordings" ] && [ "$(stat -c '%a' "$root/var/lib/uvdar")" = 750 ]; then
	ok "tmpfiles creates /var/lib/uvdar/recordings"
else
	echo "$out"
	bad "systemd-tmpfiles uvdar-hps.tmpfiles"
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
