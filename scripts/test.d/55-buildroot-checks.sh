#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Buildroot external tree, checked without Buildroot (which cannot be vendored here):
# Runs shellcheck on our scripts, buildroot/utils/check-external.py (Kconfig via kconfiglib, package
# makefile naming, defconfig, genimage/boot.cmd consistency) on the real tree and on broken
# copies it must reject, boot.cmd compiled by mkimage, and genimage.cfg run for real by
# Debian's genimage on stand-in inputs, then the card image's MBR and file systems inspected;
# the kernel config fragment merged with the kernel's kconfig. About 20 s. What only a full Buildroot build checks: docs/board-bringup.md.
set -uo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lab=${UVDAR_LAB:-$repo/.lab}
py=$lab/venv-tools/bin/python3
check=$repo/buildroot/utils/check-external.py
board=$repo/buildroot/board/de10nano
work=$lab/55-buildroot
passed=0 failed=0

ok() { echo "ok:   $1"; passed=$((passed + 1)); }
bad() { echo "FAIL: $1"; failed=$((failed + 1)); }
expect() { local n=$1; shift; if "$@" >"$work.last" 2>&1; then ok "$n"; else bad "$n"; cat "$work.last"; fi; }
# reject NAME PATTERN SED-FILE SED-EXPR: check-external.py must fail on a copy with that edit,
# reporting PATTERN (so the failure is the one the edit should cause)
reject() {
	local n=$1 pat=$2 file=$3 expr=$4 copy=$work/mutant
	rm -rf "$copy" && mkdir -p "$copy" && cp -r "$repo/buildroot" "$copy/" && ln -s "$repo/dts" "$copy/dts"
	sed -i "$expr" "$copy/buildroot/$file"
	if "$py" "$check" "$copy/buildroot" >"$work.last" 2>&1; then
		bad "check-external rejects: $n (not detected)"
	elif grep -qE "$pat" "$work.last"; then
		ok "check-external rejects: $n"
	else
		bad "check-external rejects: $n (failed, but not with /$pat/)"; cat "$work.last"
	fi
}

rm -rf "$work" && mkdir -p "$work"

mapfile -t scripts < <(find "$repo/buildroot" -name '*.sh' | sort)
scripts+=("$repo/dts/validate.sh" "$repo/scripts/setup.d/30-linux-source.sh" "$repo/scripts/setup.d/35-dtschema.sh"
	"$repo/scripts/test.d/50-dts.sh" "$repo/scripts/test.d/55-buildroot-checks.sh")
expect "shellcheck (${#scripts[@]} scripts)" shellcheck "${scripts[@]}"
expect "python syntax of check-external.py" "$py" -m py_compile "$check"
expect "check-external.py on buildroot/" "$py" "$check" "$repo/buildroot"

reject "misspelt package variable" "unknown variable UVDAR_IRQ_LICENCE" \
	package/uvdar-irq/uvdar-irq.mk 's/^UVDAR_IRQ_LICENSE =/UVDAR_IRQ_LICENCE =/'
reject "variable of another package" "does not start with UVDAR_HPS_" \
	package/uvdar-hps/uvdar-hps.mk 's/^UVDAR_HPS_SUBDIR =/UVDAR_HSP_SUBDIR =/'
reject "broken banner" "banner" package/u-dma-buf/u-dma-buf.mk '3s/.*/# udmabuf/'
reject "kernel module without kernel-module infra" "no \\\$\\(eval \\\$\\(kernel-module\\)\\)" \
	package/uvdar-irq/uvdar-irq.mk '/kernel-module/d'
reject "hook list naming an undefined hook" "hook UVDAR_HPS_NO_SUCH_HOOK" \
	package/uvdar-hps/uvdar-hps.mk 's/^UVDAR_HPS_POST_RSYNC_HOOKS += .*/& UVDAR_HPS_NO_SUCH_HOOK/'
reject "Kconfig syntax error" "kconfig" package/uvdar-hps/Config.in 's/^\tbool "uvdar-hps"/\tboool "uvdar-hps"/'
reject "dependency on a symbol nobody defines" "BR2_LINUX_KERNELS" \
	package/u-dma-buf/Config.in 's/depends on BR2_LINUX_KERNEL$/depends on BR2_LINUX_KERNELS/'
reject "defconfig value that cannot stick" "BR2_PACKAGE_UVDAR_IRQ=y does not stick" \
	package/uvdar-irq/Config.in 's/^\tdepends on BR2_LINUX_KERNEL$/\tdepends on !BR2_LINUX_KERNEL/'
reject "defconfig path that does not exist" "rootfs-overlayy does not exist" \
	configs/de10nano_uvdar_defconfig 's|rootfs-overlay"|rootfs-overlayy"|'
reject "no 0xA2 preloader partition" "0xA2 preloader" board/de10nano/genimage.cfg 's/0xA2/0x83/'
reject "boot script loading from the wrong partition" "uvdar_part is not 2" \
	board/de10nano/boot.cmd 's/setenv uvdar_part 2/setenv uvdar_part 1/'
reject "boot script naming another DTB" "uvdar_fdt is not" \
	board/de10nano/boot.cmd 's/^setenv uvdar_fdt .*/setenv uvdar_fdt socfpga_cyclone5_de10_nano.dtb/'
rm -rf "$work/mutant"

# The kernel fragment, merged into socfpga_defconfig by the kernel's own kconfig (Debian's
# linux-kbuild-6.1) over linux-source-6.1's Kconfig files: every option must survive.
ksrc=$lab/linux-source-6.1
frag=$board/linux.fragment
merge() { "$repo/buildroot/utils/check-linux-fragment.sh" "$ksrc" "$ksrc/arch/arm/configs/socfpga_defconfig" "$1"; }
expect "linux.fragment survives the merge into socfpga_defconfig" merge "$frag"
# reject_frag NAME PATTERN SED-EXPR: a broken fragment must be reported
reject_frag() {
	sed "$3" "$frag" >"$work/frag"
	if merge "$work/frag" >"$work.last" 2>&1; then bad "fragment check rejects: $1 (not detected)"
	elif grep -qE "$2" "$work.last"; then ok "fragment check rejects: $1"
	else bad "fragment check rejects: $1 (failed, but not with /$2/)"; cat "$work.last"; fi
}
reject_frag "misspelt option" "FAIL: CONFIG_DMA_CMAX=y" 's/^CONFIG_DMA_CMA=y/CONFIG_DMA_CMAX=y/'
reject_frag "option whose dependency is off" "FAIL: CONFIG_DMA_CMA=y" 's/^CONFIG_CMA=y/# CONFIG_CMA is not set/'

# post-build.sh: passes on a target tree with everything, fails when a module is missing.
fake=$work/target
for f in lib/modules/6.1.194/updates/uvdar_irq.ko lib/modules/6.1.194/updates/u-dma-buf.ko \
	usr/bin/uvdar-hps etc/uvdar/uvdar.toml usr/lib/systemd/system/uvdar-hps.service \
	usr/lib/sysusers.d/uvdar-hps.conf usr/lib/tmpfiles.d/uvdar-hps.conf; do
	mkdir -p "$fake/$(dirname "$f")" && : >"$fake/$f"
done
cp -r "$board/rootfs-overlay/." "$fake/"
expect "post-build.sh accepts a complete target tree" "$board/post-build.sh" "$fake"
rm "$fake/lib/modules/6.1.194/updates/uvdar_irq.ko"
no_module() { ! "$board/post-build.sh" "$fake" 2>"$work/pb.err" && grep -q 'uvdar_irq.ko missing' "$work/pb.err"; }
expect "post-build.sh rejects a target tree without uvdar_irq.ko" no_module

# post-image.sh: refuses to make a card without a bitstream; with one it installs it and runs
# Buildroot's genimage.sh (a stand-in here that records its arguments).
bin=$work/images
mkdir -p "$bin" "$work/br/support/scripts"
printf '#!/bin/sh\necho "$@" >"%s/genimage.args"\n' "$work" >"$work/br/support/scripts/genimage.sh"
chmod +x "$work/br/support/scripts/genimage.sh"
no_rbf() { (cd "$work/br" && ! BINARIES_DIR=$bin "$board/post-image.sh" 2>"$work/pi.err") && grep -q 'no FPGA bitstream' "$work/pi.err"; }
expect "post-image.sh refuses to build without a bitstream" no_rbf
with_rbf() {
	printf 'rbf' >"$work/my.rbf"
	(cd "$work/br" && BINARIES_DIR=$bin UVDAR_RBF=$work/my.rbf "$board/post-image.sh") &&
		cmp -s "$work/my.rbf" "$bin/uvdar.rbf" && grep -q -- "-c $board/genimage.cfg" "$work/genimage.args"
}
expect "post-image.sh installs UVDAR_RBF and runs genimage.sh with our config" with_rbf

# The overlay's mount unit: systemd-analyze verify must accept it without a word (it also checks
# that the unit name matches Where=); a misspelt key must be reported.
verify_mount() { # verify_mount FILE
	local d=$work/units out
	rm -rf "$d" && mkdir -p "$d" && cp "$1" "$d/var-lib-uvdar.mount"
	if ! out=$(cd "$d" && systemd-analyze verify --man=no ./var-lib-uvdar.mount 2>&1) || [[ -n $out ]]; then
		echo "$out"
		return 1
	fi
}
mount_unit=$board/rootfs-overlay/etc/systemd/system/var-lib-uvdar.mount
expect "systemd-analyze verify var-lib-uvdar.mount" verify_mount "$mount_unit"
sed 's/^Where=/Wher=/' "$mount_unit" >"$work/bad.mount"
bad_mount() { ! verify_mount "$work/bad.mount" >"$work/vm.out" 2>&1 && grep -q "Unknown key 'Wher'" "$work/vm.out"; }
expect "systemd-analyze verify reports a misspelt key in the mount unit" bad_mount

# boot.cmd as U-Boot will get it: mkimage wraps it; the header must say "script".
expect "mkimage compiles boot.cmd" \
	mkimage -A arm -O linux -T script -C none -n uvdar -d "$board/boot.cmd" "$work/boot.scr"
script_header() { mkimage -l "$work/boot.scr" | grep -q 'Script'; }
expect "boot.scr is a U-Boot script image" script_header

# genimage for real: stand-ins for Buildroot's outputs, then inspect the card image.
in=$work/in
mkdir -p "$in" "$work/root" "$work/tmp" "$work/out"
for f in zImage socfpga_cyclone5_de10nano_uvdar.dtb uvdar.rbf; do printf '%s stand-in\n' "$f" >"$in/$f"; done
printf 'SFP-STAND-IN' >"$in/u-boot-with-spl.sfp"
cp "$work/boot.scr" "$in/boot.scr" 2>/dev/null || true
mke2fs -q -F -t ext4 -L rootfs "$in/rootfs.ext4" 16M >/dev/null 2>&1
expect "genimage builds sdcard.img from board/de10nano/genimage.cfg" \
	genimage --rootpath "$work/root" --tmppath "$work/tmp" --inputpath "$in" \
	--outputpath "$work/out" --config "$board/genimage.cfg"
mbr_layout() {
	python3 - "$work/out/sdcard.img" <<'PY'
import struct, sys
with open(sys.argv[1], "rb") as f:
    mbr = f.read(512)
    assert mbr[510:512] == b"\x55\xaa", "no MBR signature"
    parts = [struct.unpack_from("<B3xB3xII", mbr, 446 + 16 * i) for i in range(4)]
    want = [(0x00, 0xA2), (0x80, 0x0C), (0x00, 0x83), (0x00, 0x83)]
    got = [(boot, ptype) for boot, ptype, _, _ in parts]
    assert got == want, f"partitions (bootflag, type) {got}, want {want}"
    for i, (_, _, start, count) in enumerate(parts):
        assert start * 512 % (1 << 20) == 0, f"partition {i + 1} not 1 MiB aligned"
        assert count > 0, f"partition {i + 1} empty"
    f.seek(parts[0][2] * 512)
    assert f.read(12) == b"SFP-STAND-IN", "0xA2 partition does not start with the preloader image"
print("MBR:", parts)
PY
}
expect "MBR: 0xA2 preloader first, bootable FAT, root, data; 1 MiB aligned" mbr_layout
vfat_files() {
	local f listing
	listing=$(mdir -b -i "$work/out/boot.vfat" ::) || return 1
	for f in zImage socfpga_cyclone5_de10nano_uvdar.dtb boot.scr uvdar.rbf; do
		grep -qi "/$f\$" <<<"$listing" || { echo "missing $f in boot.vfat: $listing"; return 1; }
	done
}
expect "boot.vfat holds kernel, DTB, boot.scr and bitstream" vfat_files
data_label() { [[ $(e2label "$work/out/data.ext4") == uvdar-data ]]; }
expect "data partition is ext4 labelled uvdar-data (var-lib-uvdar.mount)" data_label

echo "55-buildroot-checks: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
