#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Extract the parts of Debian's linux-source-6.1 that the repository needs into
# ${UVDAR_LAB:-<repo>/.lab}/linux-source-6.1:
#   arch/arm/boot/dts      socfpga dtsi files and the DE0-Nano-SoC board tree (make -C dts)
#   include/dt-bindings    GIC/IRQ/reset/clock macros used by the dts files
#   include/uapi/linux/input-event-codes.h   target of dt-bindings/input/linux-event-codes.h
#   scripts/checkpatch.pl, scripts/spelling.txt, scripts/const_structs.checkpatch   (kmod checks)
#   drivers/tty/serial/xilinx_uartps.c                                               (QEMU zynq console)
#   every Kconfig file, scripts/Kconfig.include and the scripts/*.sh it runs,
#   arch/arm/configs/socfpga_defconfig
#       (scripts/test.d/55 merges buildroot/board/de10nano/linux.fragment into socfpga_defconfig
#       with kconfiglib and checks every option survives)
# The .deb is fetched with `apt-get download` (no root needed, nothing installed on the host)
# and kept in the lab so a rerun does no network traffic. Idempotent: a stamp file records the
# package version and the member list; if both match, nothing is done.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lab=${UVDAR_LAB:-$repo/.lab}
dest=$lab/linux-source-6.1
debdir=$lab/debs
pkg=linux-source-6.1

members=(
	arch/arm/boot/dts
	include/dt-bindings
	include/uapi/linux/input-event-codes.h
	scripts/checkpatch.pl
	scripts/spelling.txt
	scripts/const_structs.checkpatch
	drivers/tty/serial/xilinx_uartps.c
	scripts/Kconfig.include
	arch/arm/configs/socfpga_defconfig
	'*Kconfig*'
	'scripts/*.sh'
)

version=$(apt-cache policy "$pkg" | awk '/Candidate:/ { print $2 }')
if [[ -z $version || $version == "(none)" ]]; then
	echo "30-linux-source: apt knows no candidate for $pkg (run apt-get update)" >&2
	exit 1
fi
stamp_want="$version ${members[*]}"
if [[ -f $dest/.stamp && $(cat "$dest/.stamp") == "$stamp_want" ]]; then
	echo "30-linux-source: $pkg $version already extracted in $dest"
	exit 0
fi

mkdir -p "$debdir"
# apt-get download names the file <pkg>_<version with ':' escaped>_all.deb
deb=$(find "$debdir" -maxdepth 1 -name "${pkg}_${version//:/%3a}_all.deb" -print -quit)
if [[ -z $deb ]]; then
	echo "30-linux-source: downloading $pkg $version"
	(cd "$debdir" && apt-get download "$pkg=$version")
	deb=$(find "$debdir" -maxdepth 1 -name "${pkg}_${version//:/%3a}_all.deb" -print -quit)
fi
[[ -n $deb ]] || { echo "30-linux-source: download of $pkg $version failed" >&2; exit 1; }

# Extract into a scratch directory first and rename at the end, so an interrupted run never
# leaves a half-filled tree behind a valid stamp.
tmp=$(mktemp -d "$lab/.linux-source.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
echo "30-linux-source: extracting ${#members[@]} paths from $(basename "$deb")"
dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp" ./usr/src/linux-source-6.1.tar.xz
tar -xJf "$tmp/usr/src/linux-source-6.1.tar.xz" -C "$tmp" --wildcards \
	"${members[@]/#/linux-source-6.1/}"
rm -f "$tmp/usr/src/linux-source-6.1.tar.xz"
echo "$stamp_want" >"$tmp/linux-source-6.1/.stamp"
rm -rf "$dest"
mv "$tmp/linux-source-6.1" "$dest"
echo "30-linux-source: $pkg $version ready in $dest"
