#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Two more kernels for the uvdar_irq QEMU tests (kmod/test/run --kernel rt|6.12), next to the
# Debian 12 armmp one of 20-kernel.sh (which must have run: the armhf modpost and busybox
# are shared):
#   $LAB/kernel-rt    Debian 12's 6.1 rt-armmp (PREEMPT_RT): image extracted, headers installed
#                     like the armmp ones (same dummy compiler package, same 6.1 kbuild);
#   $LAB/kernel-6.12  Debian 13 (trixie)'s 6.12 armmp: image, headers, kbuild and the armhf libc
#                     they need all extracted, nothing installed. Trixie comes from a private apt
#                     list in $LAB/kernel-6.12/apt (like qemu-lab.md's private deb-src list);
#                     /etc/apt is not touched. The kbuild host programs are the armhf ones under
#                     qemu-arm-static with trixie's libc (the amd64 ones need glibc 2.38 and have
#                     the wrong of_device_id size, qemu-lab §2), and the compiler is bookworm's
#                     arm-linux-gnueabihf-gcc-12 (the headers name gcc-14, which bookworm lacks).
# Each directory gets `release`, `vmlinuz`, `dtbs` and `kmake.conf` (make variables read by
# kmod/Makefile with KLAB=<dir>). Idempotent: every step checks whether its result is there.
set -euo pipefail

repo=$(cd "$(dirname "$0")/../.." && pwd)
LAB=${UVDAR_LAB:-$repo/.lab}
APT=(apt-get -o DPkg::Lock::Timeout=300)
if [ ! -x "$LAB/kernel/modpost-armhf" ]; then
	echo "21-kernels-more: run 20-kernel.sh first (armhf modpost)" >&2
	exit 1
fi

# --- Debian 12 rt-armmp (PREEMPT_RT), same ABI number as armmp
R=$LAB/kernel-rt
mkdir -p "$R/debs"
base=$(cat "$LAB/kernel/release")
rtver=${base%-armmp}-rt-armmp
if [ ! -f "$R/kimg/boot/vmlinuz-$rtver" ]; then
	debs=("$R/debs/linux-image-${rtver}_"*.deb)
	if [ ! -e "${debs[0]}" ]; then
		(cd "$R/debs" && "${APT[@]}" download "linux-image-$rtver:armhf") >&2
		debs=("$R/debs/linux-image-${rtver}_"*.deb)
	fi
	rm -rf "$R/kimg"
	dpkg-deb -x "${debs[0]}" "$R/kimg"
fi
if [ ! -f "/usr/src/linux-headers-$rtver/Makefile" ]; then
	# The dummy linux-compiler-gcc-12-arm of 20-kernel.sh satisfies these headers too.
	"${APT[@]}" install -y --no-install-recommends "linux-headers-$rtver:armhf" >&2
fi
echo "$rtver" > "$R/release"
ln -sfn "kimg/boot/vmlinuz-$rtver" "$R/vmlinuz"
ln -sfn "kimg/usr/lib/linux-image-$rtver" "$R/dtbs"
cat > "$R/kmake.conf" <<CONF
# written by scripts/setup.d/21-kernels-more.sh
KREL = $rtver
KDIR = /usr/src/linux-headers-$rtver
MODPOST = $LAB/kernel/modpost-armhf
CONF

# --- Debian 13 (trixie) 6.12 armmp, all extracted
T=$LAB/kernel-6.12
A=$T/apt
mkdir -p "$A/lists/partial" "$A/cache/archives/partial" "$T/debs"
cat > "$A/sources.list" <<'LIST'
deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian trixie main
deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian-security trixie-security main
LIST
TAPT=(-o Dir::Etc::SourceList="$A/sources.list" -o Dir::Etc::SourceParts=/nonexistent
	-o Dir::State::Lists="$A/lists" -o Dir::Cache="$A/cache" -o Acquire::Languages=none
	-o APT::Architectures::=amd64 -o APT::Architectures::=armhf)
# The private lists are refreshed only when missing (a rerun does no network traffic).
if ! ls "$A/lists/"*trixie*armhf_Packages* >/dev/null 2>&1; then
	apt-get "${TAPT[@]}" update >&2
fi
tver=$(apt-cache "${TAPT[@]}" depends linux-image-armmp:armhf |
	sed -n 's/.*Depends: linux-image-\(.*\):armhf/\1/p' | head -n1)
if [ -z "$tver" ]; then
	echo "21-kernels-more: cannot resolve trixie's linux-image-armmp:armhf" >&2
	exit 1
fi
up=${tver%-armmp} # 6.12.121+deb13
root=$T/root
hdr=$root/usr/src/linux-headers-$tver
kb=$root/usr/lib/linux-kbuild-${up}
if [ ! -f "$T/stamp" ] || [ "$(cat "$T/stamp")" != "$tver" ]; then
	rm -rf "$T/debs" "$root"
	mkdir -p "$T/debs"
	(cd "$T/debs" && apt-get "${TAPT[@]}" download "linux-image-$tver:armhf" \
		"linux-headers-$tver:armhf" "linux-headers-$up-common" "linux-kbuild-$up:armhf" \
		libc6:armhf libelf1t64:armhf zlib1g:armhf) >&2
	for d in "$T"/debs/*.deb; do dpkg-deb -x "$d" "$root"; done
	# The armhf programs' interpreter is /lib/ld-linux-armhf.so.3 (merged /usr in trixie).
	ln -sfn usr/lib "$root/lib"
	# The headers include their -common Makefile by absolute path: point it into the extract.
	sed -i "s#^include /usr/src/#include $root/usr/src/#" "$hdr/Makefile"
	# Every ELF host program of kbuild runs under qemu-arm-static with trixie's armhf libc.
	find "$kb" -type f | while read -r f; do
		if [ "$(head -c4 "$f" | od -An -c | tr -d ' ')" = '177ELF' ]; then
			mv "$f" "$f.armhf"
			printf '#!/bin/sh\nexec qemu-arm-static -L "%s" "%s.armhf" "$@"\n' "$root" "$f" > "$f"
			chmod +x "$f"
		fi
	done
	echo "$tver" > "$T/stamp"
fi
echo "$tver" > "$T/release"
ln -sfn "root/boot/vmlinuz-$tver" "$T/vmlinuz"
ln -sfn "root/usr/lib/linux-image-$tver" "$T/dtbs"
cat > "$T/kmake.conf" <<CONF
# written by scripts/setup.d/21-kernels-more.sh
KREL = $tver
KDIR = $hdr
MODPOST = $hdr/scripts/mod/modpost.real-lsb-32
KCC = arm-linux-gnueabihf-gcc-12
CONF
echo "21-kernels-more: kernels $rtver and $tver ready in $R and $T"
