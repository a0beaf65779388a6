#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Merge a kernel config fragment into a defconfig the way Buildroot does (defconfig, then the
# fragment, then olddefconfig) with the kernel's own kconfig tool, and check that every option
# the fragment asks for is in the result. An option with unmet dependencies or a misspelt name
# is otherwise dropped without an error (scripts/kconfig/merge_config.sh only warns).
#
# The tool is Debian's linux-kbuild-6.1 `conf`, run over linux-source-6.1's Kconfig files
# (scripts/setup.d/30-linux-source.sh); $(CC) probes in Kconfig run the Debian cross compiler.
#
# usage: check-linux-fragment.sh KERNEL_SRC DEFCONFIG FRAGMENT
set -euo pipefail

if [[ $# -ne 3 ]]; then
	echo "usage: $0 KERNEL_SRC DEFCONFIG FRAGMENT" >&2
	exit 2
fi
ksrc=$(cd "$1" && pwd)
defconfig=$2
fragment=$3
conf=${KCONFIG_CONF:-/usr/lib/linux-kbuild-6.1/scripts/kconfig/conf}
[[ -x $conf ]] || { echo "check-linux-fragment: no $conf (apt-get install linux-kbuild-6.1)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cat "$defconfig" "$fragment" >"$work/.config"
(
	cd "$ksrc"
	KCONFIG_CONFIG=$work/.config srctree=$ksrc ARCH=arm SRCARCH=arm KERNELVERSION=6.1 \
		CC=arm-linux-gnueabihf-gcc LD=arm-linux-gnueabihf-ld HOSTCC=gcc \
		"$conf" --olddefconfig Kconfig >"$work/conf.log" 2>&1
) || { cat "$work/conf.log" >&2; exit 1; }

passed=0 failed=0
while IFS= read -r line; do
	if [[ $line =~ ^(CONFIG_[A-Za-z0-9_]+)=(.*)$ ]]; then
		sym=${BASH_REMATCH[1]} want="${BASH_REMATCH[1]}=${BASH_REMATCH[2]}"
	elif [[ $line =~ ^#\ (CONFIG_[A-Za-z0-9_]+)\ is\ not\ set$ ]]; then
		sym=${BASH_REMATCH[1]} want="# ${BASH_REMATCH[1]} is not set"
	else
		continue
	fi
	got=$(grep -E "^(# )?${sym}[= ]" "$work/.config" || true)
	# An option that is off may also be absent (its menu is hidden); that still means "off".
	if [[ $got == "$want" || ($want == "# $sym is not set" && -z $got) ]]; then
		echo "ok:   $want"
		passed=$((passed + 1))
	else
		echo "FAIL: $want requested, merged config has '${got:-nothing}'"
		failed=$((failed + 1))
	fi
done <"$fragment"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
