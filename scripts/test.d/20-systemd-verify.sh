#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Checks the files in systemd/: `systemd-analyze verify` on the unit as installed (any warning
# fails: verify exits 0 on unknown keys), `systemd-analyze security --offline` on it (prints the
# exposure figure, fails above 2.5), and the sysusers/tmpfiles files applied to a scratch root.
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

# The unit as installed: a root with the unit in /usr/lib/systemd/system, the daemon binary at
# its ExecStart path (the armv7 board build of step 11 if there, else the host build), /bin/kill
# for ExecReload and the host's own units (sysinit.target and the rest the unit depends on).
inst="$scratch/installed"
mkdir -p "$inst/usr/lib/systemd" "$inst/usr/bin" "$inst/bin" "$inst/etc"
cp -a /usr/lib/systemd/system "$inst/usr/lib/systemd/"
cp systemd/uvdar-hps.service "$inst/usr/lib/systemd/system/"
cp /bin/kill "$inst/bin/"
bin=target/armv7-unknown-linux-gnueabihf/release/uvdar-hps
[ -x "$bin" ] || bin=target/debug/uvdar-hps
[ -x "$bin" ] || cargo build -q --locked -p uvdar-hps
if cp "$bin" "$inst/usr/bin/uvdar-hps"; then
	echo "installed $bin as /usr/bin/uvdar-hps"
fi
if out=$(systemd-analyze verify --root="$inst" uvdar-hps.service 2>&1) && [ -z "$out" ]; then
	ok "systemd-analyze verify --root (unit and binary installed) uvdar-hps.service"
else
	echo "$out"
	bad "systemd-analyze verify uvdar-hps.service"
fi
# The exposure figure (0.0 best .. 10.0 worst); the step fails above 2.5.
sec=$(systemd-analyze security --offline=yes --root="$inst" uvdar-hps.service 2>&1)
grep -E '^✗' <<<"$sec"
exposure=$(sed -n 's/.*Overall exposure level for uvdar-hps.service: \([0-9.]*\).*/\1/p' <<<"$sec")
echo "figure: systemd-analyze security --offline=yes exposure of uvdar-hps.service: ${exposure:-?}"
if [ -n "$exposure" ] && awk -v e="$exposure" 'BEGIN { exit !(e <= 2.5) }'; then
	ok "exposure $exposure <= 2.5"
else
	echo "$sec"
	bad "exposure ${exposure:-unknown} above 2.5"
fi
# The properties the issues ask for are really there.
for want in '^Type=notify$' '^WatchdogSec=' '^DeviceAllow=/dev/uvdar-irq' '^DeviceAllow=/dev/udmabuf0' \
	'^RuntimeDirectory=uvdar$' '^SystemCallFilter=@system-service$' '^RestrictSUIDSGID=yes$' \
	'^ProtectProc=invisible$' '^ProcSubset=pid$' '^UMask=0027$' '^CapabilityBoundingSet=$'; do
	if grep -qE "$want" systemd/uvdar-hps.service; then ok "unit has $want"; else bad "unit lacks $want"; fi
done
# No /dev/mem and no raw I/O by default (the opt-in fallback is a drop-in, see the unit).
if grep -qE '^(DeviceAllow=/dev/mem|[A-Za-z]*Capabilit.*CAP_SYS_RAWIO)' systemd/uvdar-hps.service; then
	bad "unit grants /dev/mem or CAP_SYS_RAWIO"
else
	ok "unit grants neither /dev/mem nor CAP_SYS_RAWIO"
fi
if grep -qE '^PrivateDevices=yes' systemd/uvdar-hps.service; then
	bad "unit must not use PrivateDevices=yes (hides the device nodes)"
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
