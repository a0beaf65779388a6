#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Kernel lab for kmod/: Debian's armmp kernel (image extracted, never installed), its headers
# (installed through a dummy compiler package), the armhf modpost (Debian's amd64 one has the
# wrong struct layout for ARM) and busybox-static:armhf (extracted, not installed).
# Idempotent: every step checks whether its result is already there. See
# ../shared/docs/qemu-lab.md §1-§3 for the traps this works around.
set -euo pipefail

repo=$(cd "$(dirname "$0")/../.." && pwd)
LAB=${UVDAR_LAB:-$repo/.lab}
K=$LAB/kernel
mkdir -p "$K/debs"
APT=(apt-get -o DPkg::Lock::Timeout=300)

# The ABI number (-58) moves with security updates: resolve it from the meta package.
kver=$(apt-cache depends linux-image-armmp:armhf | sed -n 's/.*Depends: linux-image-\(.*\):armhf/\1/p' | head -n1)
if [ -z "$kver" ]; then
	echo "20-kernel: cannot resolve linux-image-armmp:armhf (run apt-get update)" >&2
	exit 1
fi
echo "$kver" > "$K/release"

# download PKG: fetch PKG's .deb into $K/debs unless a matching one is there.
download() {
	local pkg=$1 name=${1%%:*}
	local debs=("$K/debs/${name}_"*.deb)
	if [ ! -e "${debs[0]}" ]; then
		(cd "$K/debs" && "${APT[@]}" download "$pkg") >&2 || return 1
		debs=("$K/debs/${name}_"*.deb)
	fi
	echo "${debs[0]}"
}

# 1. The kernel image and its DTBs, extracted (installing it would pull libc6:armhf and
# upgrade the host's libc, qemu-lab §1 trap 2).
if [ ! -f "$K/kimg/boot/vmlinuz-$kver" ]; then
	deb=$(download "linux-image-$kver:armhf")
	rm -rf "$K/kimg"
	dpkg-deb -x "$deb" "$K/kimg"
fi
ln -sfn "kimg/boot/vmlinuz-$kver" "$K/vmlinuz"
ln -sfn "kimg/usr/lib/linux-image-$kver" "$K/dtbs"

# 2. Headers: the real package, made installable by a dummy linux-compiler-gcc-12-arm
# (its real dependency chain ends at the uninstallable binutils:armhf, trap 1).
if [ ! -f "/usr/src/linux-headers-$kver/Makefile" ]; then
	if ! dpkg -s linux-compiler-gcc-12-arm:armhf >/dev/null 2>&1 &&
		! dpkg -s linux-compiler-gcc-12-arm >/dev/null 2>&1; then
		d=$K/dummy-compiler
		rm -rf "$d" && mkdir -p "$d/DEBIAN"
		cat > "$d/DEBIAN/control" <<'CTRL'
Package: linux-compiler-gcc-12-arm
Version: 99:0-dummy
Architecture: all
Multi-Arch: foreign
Maintainer: uvdar-hps lab <lab@example.invalid>
Depends: gcc-12-arm-linux-gnueabihf
Description: stand-in so linux-headers-*-armmp:armhf installs on an amd64 host
CTRL
		dpkg-deb --build "$d" "$K/linux-compiler-dummy.deb" >/dev/null
		"${APT[@]}" install -y --no-install-recommends "$K/linux-compiler-dummy.deb" >&2
	fi
	"${APT[@]}" install -y --no-install-recommends "linux-headers-$kver:armhf" >&2
fi

# 3. Debian's armhf modpost, run under qemu-user (the amd64 one mis-sizes of_device_id, §2).
if [ ! -x "$K/kbuild-armhf/usr/lib/linux-kbuild-6.1/scripts/mod/modpost.real-lsb-32" ]; then
	deb=$(download "linux-kbuild-6.1:armhf")
	rm -rf "$K/kbuild-armhf"
	dpkg-deb -x "$deb" "$K/kbuild-armhf"
fi
cat > "$K/modpost-armhf" <<WRAP
#!/bin/sh
exec qemu-arm-static -L /usr/arm-linux-gnueabihf \\
	"$K/kbuild-armhf/usr/lib/linux-kbuild-6.1/scripts/mod/modpost.real-lsb-32" "\$@"
WRAP
chmod +x "$K/modpost-armhf"

# 4. busybox-static:armhf, extracted (installing it puts an ARM binary at /bin/busybox, trap 3).
if [ ! -x "$K/busybox/bin/busybox" ]; then
	deb=$(download "busybox-static:armhf")
	rm -rf "$K/busybox"
	dpkg-deb -x "$deb" "$K/busybox"
fi

# checkpatch.pl (for scripts/test.d/40-kmod.sh) comes with the linux-source-6.1 extract that
# 30-linux-source.sh makes in $LAB/linux-source-6.1; it is not fetched twice here.
echo "20-kernel: kernel $kver ready in $K"
