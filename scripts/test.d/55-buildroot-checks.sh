#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# The Buildroot external tree, checked two ways.
# Without Buildroot: shellcheck on our scripts, buildroot/utils/check-external.py (what Buildroot
# cannot check: users agree across files, licence and hash files, the shipped cargo profile,
# board-file consistency) on the real tree and on broken copies it must reject, boot.cmd compiled
# by mkimage, genimage.cfg run by Debian's genimage, the kernel fragment merged by kconfig.
# With Buildroot itself ($BUILDROOT, or the snapshot in ${UVDAR_SHARED:-<repo>/../shared}/tools/
# buildroot unpacked into the lab; skipped with the reason when neither is there), offline:
# defconfig/savedefconfig/show-info/printvars, utils/check-package -b, the shipped cargo profile
# (Buildroot's build command run through cargo --unit-graph), mkusers, fakeroot_tmpfiles.sh,
# systemctl preset-all, check-hash, legal-info of our local packages, post-build/post-image with
# Buildroot's genimage.sh. About 2 minutes. What only a full build checks: docs/board-bringup.md.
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
# reporting PATTERN (so the failure is the one the edit should cause); SED-EXPR DELETE removes FILE
reject() {
	local n=$1 pat=$2 file=$3 expr=$4 copy=$work/mutant
	rm -rf "$copy" && mkdir -p "$copy" && cp -r "$repo/buildroot" "$copy/" &&
		for f in dts systemd config kmod Cargo.toml LICENSE-MIT LICENSE-APACHE; do ln -s "$repo/$f" "$copy/$f"; done
	if [[ $expr == DELETE ]]; then rm "$copy/buildroot/$file"; else sed -i "$expr" "$copy/buildroot/$file"; fi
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
reject "no users table" "no UVDAR_HPS_USERS" package/uvdar-hps/uvdar-hps.mk '/^define UVDAR_HPS_USERS/,/^endef/d'
reject "users table without group i2c" "udev.*|group i2c" package/uvdar-hps/uvdar-hps.mk 's/ - i2c UVDAR daemon/ - - UVDAR daemon/;/I2C bus devices/d'
reject "users table disagreeing with sysusers on the uid" "sysusers user uvdar" package/uvdar-hps/uvdar-hps.mk 's/^\tuvdar 900 /\tuvdar 901 /'
reject "no licence files" "UVDAR_IRQ_LICENSE_FILES is empty" package/uvdar-irq/uvdar-irq.mk '/^UVDAR_IRQ_LICENSE_FILES/d'
reject "licence hash that does not match" "wrong sha256 for LICENSE-MIT" package/uvdar-hps/uvdar-hps.hash 's/  b28c/  c28c/'
reject "legal-info would archive target/" "without its exclusions for legal-info" package/uvdar-hps/uvdar-hps.mk '/^uvdar-hps-legal-info:/d'
reject "no hash file for u-dma-buf" "no u-dma-buf.hash" package/u-dma-buf/u-dma-buf.hash DELETE
reject "hashes not forced" "BR2_DOWNLOAD_FORCE_CHECK_HASHES" configs/de10nano_uvdar_defconfig '/^BR2_DOWNLOAD_FORCE_CHECK_HASHES/d'
reject "kernel version without a hash" "no sha256 for linux-6.1.183.tar.xz" patches/linux/linux.hash '/linux-6.1.183.tar.xz/d'
reject "Buildroot's opt-level kept" "CARGO_PROFILE_RELEASE_OPT_LEVEL" package/uvdar-hps/uvdar-hps.mk 's/-u CARGO_PROFILE_RELEASE_OPT_LEVEL //'
reject "no time-sync client" "BR2_PACKAGE_CHRONY" configs/de10nano_uvdar_defconfig '/^BR2_PACKAGE_CHRONY=y/d'
reject "chrony without a server" "one server line" board/de10nano/rootfs-overlay/etc/chrony.conf '/^server /d'
# shellcheck disable=SC2016 # a sed address, not a shell expansion
reject "DTB listed twice" "listed twice" configs/de10nano_uvdar_defconfig '$a BR2_LINUX_KERNEL_INTREE_DTS_NAME="socfpga_cyclone5_de10nano_uvdar"'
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
for f in lib/modules/6.1.183/updates/uvdar_irq.ko lib/modules/6.1.183/updates/u-dma-buf.ko \
	usr/bin/uvdar-hps etc/uvdar/uvdar.toml usr/lib/systemd/system/uvdar-hps.service \
	usr/lib/sysusers.d/uvdar-hps.conf usr/lib/tmpfiles.d/uvdar-hps.conf usr/sbin/chronyd; do
	mkdir -p "$fake/$(dirname "$f")" && : >"$fake/$f"
done
cp -r "$board/rootfs-overlay/." "$fake/"
expect "post-build.sh accepts a complete target tree" "$board/post-build.sh" "$fake"
rm "$fake/lib/modules/6.1.183/updates/uvdar_irq.ko"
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

# buildroot_checks: everything below runs Buildroot's own make, scripts and checkers ($br).
buildroot_checks() {
	local out=$work/br-out dl=$work/br-dl ext=$repo/buildroot
	local defconfig=$ext/configs/de10nano_uvdar_defconfig
	mkdir -p "$dl"
	brmake() { make -C "$br" --no-print-directory -s BR2_EXTERNAL="$ext" O="$out" BR2_DL_DIR="$dl" "$@"; }
	expect "buildroot: make de10nano_uvdar_defconfig" brmake de10nano_uvdar_defconfig
	# Every line of our defconfig (values and `is not set`) must be in .config as written.
	kept() {
		local line missing=0
		while IFS= read -r line; do
			grep -qxF -- "$line" "$out/.config" || { echo "dropped or changed: $line"; missing=1; }
		done < <(grep -E '^(BR2_|# BR2_.* is not set$)' "$defconfig")
		return "$missing"
	}
	expect "buildroot: every defconfig symbol kept in .config" kept
	# One make (Buildroot parses every package makefile each time): savedefconfig, show-info,
	# and printvars for every variable the checks below use, quoted (some span lines), split
	# into one file per variable under $work/pv.
	local vars="LINUX_DTS_NAME UVDAR_HPS_HASH_FILES UVDAR_IRQ_HASH_FILES U_DMA_BUF_HASH_FILES LINUX_HASH_FILES BR2_DOWNLOAD_FORCE_CHECK_HASHES UVDAR_HPS_BUILD_CMDS PACKAGES_USERS"
	query() {
		brmake savedefconfig show-info printvars BR2_DEFCONFIG="$work/saved_defconfig" \
			VARS="$vars" QUOTED_VARS=YES >"$work/printvars" || return 1
		grep '^{' "$work/printvars" >"$work/show-info.json" || { echo "no show-info output"; return 1; }
		rm -rf "$work/pv" && mkdir -p "$work/pv"
		# shellcheck disable=SC2086 # one argument per variable name
		"$py" - "$work/printvars" "$work/pv" $vars <<'PY'
import os, re, sys
text = open(sys.argv[1]).read()
got = {m[1]: m[2].replace("'\\''", "'")
       for m in re.finditer(r"^([A-Za-z0-9_]+)='((?:[^']|'\\'')*)'$", text, re.M | re.S)}
for var in sys.argv[3:]:
    assert var in got, f"printvars did not print {var}"
    with open(os.path.join(sys.argv[2], var), "w") as f:
        f.write(got[var])
PY
	}
	expect "buildroot: make savedefconfig show-info printvars" query
	# savedefconfig: what it writes must all be in our defconfig (ours may add defaults).
	saved() {
		local line extra=0
		while IFS= read -r line; do
			grep -qxF -- "$line" "$defconfig" || { echo "savedefconfig has, defconfig lacks: $line"; extra=1; }
		done <"$work/saved_defconfig"
		echo "defaults stated in the defconfig:" \
			"$(grep -E '^BR2_' "$defconfig" | grep -cvxFf "$work/saved_defconfig")"
		return "$extra"
	}
	expect "buildroot: savedefconfig changes nothing but defaults" saved
	# show-info: our packages parse, with their dependencies, licences and sources.
	show_info() {
		"$py" - "$work/show-info.json" <<'PY'
import json, sys
info = json.load(open(sys.argv[1]))
want = {
    "uvdar-hps": {"host-rustc", "toolchain"},
    "uvdar-irq": {"linux", "toolchain"},
    "u-dma-buf": {"linux", "toolchain"},
    "chrony": {"libcap"},
}
for pkg, deps in want.items():
    assert pkg in info, f"{pkg} not in show-info"
    got = set(info[pkg]["dependencies"])
    assert deps <= got, f"{pkg}: dependencies {sorted(got)} lack {sorted(deps - got)}"
    assert info[pkg]["licenses"], f"{pkg}: no licence"
assert info["uvdar-hps"]["licenses"].startswith("MIT or Apache-2.0"), info["uvdar-hps"]["licenses"]
assert info["uvdar-irq"]["licenses"] == "GPL-2.0"
assert info["linux"]["version"] == "6.1.183", info["linux"]["version"]
assert "systemd-timesyncd" not in json.dumps(info["systemd"]), "timesyncd"
print({p: info[p]["version"] for p in want})
PY
	}
	expect "buildroot: show-info lists our packages with their dependencies" show_info
	pv() { sed 's/^[[:space:]]*//;s/[[:space:]]*$//' "$work/pv/$1"; }
	one_dtb() { [[ $(pv LINUX_DTS_NAME) == socfpga_cyclone5_de10nano_uvdar ]] || { echo "LINUX_DTS_NAME='$(pv LINUX_DTS_NAME)'"; return 1; }; }
	expect "buildroot: the DTB is built once (LINUX_DTS_NAME)" one_dtb
	hash_files() {
		[[ $(pv BR2_DOWNLOAD_FORCE_CHECK_HASHES) == y ]] || { echo "BR2_DOWNLOAD_FORCE_CHECK_HASHES off"; return 1; }
		local f
		for f in "$(pv LINUX_HASH_FILES)" "$(pv U_DMA_BUF_HASH_FILES)" "$(pv UVDAR_HPS_HASH_FILES)" "$(pv UVDAR_IRQ_HASH_FILES)"; do
			# each is "pkgdir-hash global-patch-dir-hash"; at least one must exist
			local any=0 h
			for h in $f; do [[ -f $h ]] && any=1; done
			[[ $any == 1 ]] || { echo "no hash file among: $f"; return 1; }
		done
	}
	expect "buildroot: a hash file for the kernel, u-dma-buf and our packages" hash_files

	# Buildroot's check-hash, as the download and legal-info steps call it.
	local chk=$br/support/download/check-hash
	# chk_with VAR FILE BASENAME: check-hash FILE against the hash files printvars gave for VAR
	chk_with() { local -a h; read -ra h <<<"$(pv "$1")"; "$chk" "$2" "$3" "${h[@]}"; }
	udmabuf_closed() {
		printf 'not the tarball' >"$work/u-dma-buf-5.5.0.tar.gz"
		chk_with U_DMA_BUF_HASH_FILES "$work/u-dma-buf-5.5.0.tar.gz" u-dma-buf-5.5.0.tar.gz >"$work/ch.out" 2>&1
		local rc=$?
		[[ $rc -eq 2 || $rc -eq 3 ]] || { cat "$work/ch.out"; echo "check-hash exit $rc"; return 1; }
	}
	expect "buildroot: check-hash refuses an unrecorded or wrong u-dma-buf tarball" udmabuf_closed
	kernel_hash() {
		printf 'not the kernel' >"$work/linux-6.1.183.tar.xz"
		! chk_with LINUX_HASH_FILES "$work/linux-6.1.183.tar.xz" linux-6.1.183.tar.xz >"$work/ch.out" 2>&1 &&
			grep -q 'has wrong sha256 hash' "$work/ch.out"
	}
	expect "buildroot: check-hash checks linux-6.1.183.tar.xz against patches/linux/linux.hash" kernel_hash
	licence_hashes() {
		chk_with UVDAR_HPS_HASH_FILES "$repo/LICENSE-MIT" LICENSE-MIT &&
			chk_with UVDAR_HPS_HASH_FILES "$repo/LICENSE-APACHE" LICENSE-APACHE &&
			chk_with UVDAR_IRQ_HASH_FILES "$repo/kmod/COPYING" COPYING
	} >"$work/ch.out" 2>&1
	expect "buildroot: check-hash accepts our licence files" licence_hashes

	# check-package -b on every file of the external tree, then on a copy with a known mistake.
	local cp_env=(env PATH="$lab/venv-tools/bin:$PATH")
	check_package() {
		local dir=$1 log
		log=$(cd "$dir" && find . -type f -not -name '*.pyc' -print0 | sort -z |
			xargs -0 "${cp_env[@]}" "$py" "$br/utils/check-package" -b 2>&1)
		echo "$log"
		grep -q '^0 warnings generated' <<<"$log"
	}
	expect "buildroot: utils/check-package -b, no warning" check_package "$ext"
	check_package_mutant() {
		rm -rf "$work/cp-mutant" && cp -r "$ext" "$work/cp-mutant"
		sed -i 's/^UVDAR_IRQ_LICENSE_FILES =/UVDAR_IQR_LICENSE_FILES =/' "$work/cp-mutant/package/uvdar-irq/uvdar-irq.mk"
		! check_package "$work/cp-mutant" >"$work/cp.out" 2>&1 && grep -q 'possible typo.*UVDAR_IQR_LICENSE_FILES' "$work/cp.out"
	}
	expect "buildroot: check-package reports a misspelt package variable" check_package_mutant

	# The shipped binary's profile: Buildroot's own build command for uvdar-hps (printvars,
	# with its environment), run with a cargo that asks the real cargo for the unit graph.
	profile() {
		local cmd
		cmd=$(pv UVDAR_HPS_BUILD_CMDS)
		[[ $cmd == "cd  && "* ]] || { echo "unexpected build command: ${cmd:0:80}"; return 1; }
		mkdir -p "$out/host/bin"
		# The stand-in records cargo's environment, then runs the real cargo (with the user's
		# CARGO_HOME: Buildroot's is empty here) for --unit-graph, which shows the final profile.
		cat >"$out/host/bin/cargo" <<SH
#!/bin/sh
env >"$work/cargo.env"
export CARGO_HOME="${CARGO_HOME:-$HOME/.cargo}"
PATH="$PATH" exec "$(command -v cargo)" "\$@" --unit-graph -Z unstable-options
SH
		chmod +x "$out/host/bin/cargo"
		(eval "cd $repo/crates/uvdar-hps && ${cmd#cd  && }") >"$work/unit-graph.json" 2>"$work/unit-graph.err" ||
			{ cat "$work/unit-graph.err"; return 1; }
		rm -f "$out/host/bin/cargo"
		"$py" - "$work/unit-graph.json" "$work/cargo.env" <<'PY'
import json, sys
graph = json.load(open(sys.argv[1]))
env = dict(l.rstrip("\n").split("=", 1) for l in open(sys.argv[2]) if "=" in l)
units = [u for u in graph["units"] if u["target"]["name"] == "uvdar-hps" and "bin" in u["target"]["kind"]]
assert units, "no uvdar-hps binary unit"
p = units[0]["profile"]
want = {"name": "release", "opt_level": "3", "lto": "fat", "codegen_units": 1, "panic": "unwind"}
got = {k: p[k] for k in want}
assert got == want, f"profile {got}, want {want}"
assert "twin" not in units[0]["features"], units[0]["features"]
flags = env.get("CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUSTFLAGS", "")
assert "-Ctarget-cpu=cortex-a9" in flags, flags
assert env.get("CARGO_BUILD_TARGET") == "armv7-unknown-linux-gnueabihf", env.get("CARGO_BUILD_TARGET")
print("uvdar-hps binary:", got, "features", units[0]["features"], "RUSTFLAGS", flags)
PY
	}
	expect "buildroot: uvdar-hps builds with the workspace release profile and target-cpu=cortex-a9" profile

	# A target skeleton holding what our packages and the overlay install, plus what the
	# packages we rely on put there (Buildroot's skeleton, chrony.service, systemd's presets).
	local tgt=$work/br-target
	rm -rf "$tgt" && mkdir -p "$tgt"
	cp -a "$br/system/skeleton/." "$tgt/"
	mkdir -p "$tgt/usr/lib/tmpfiles.d" "$tgt/usr/lib/systemd/system" "$tgt/usr/lib/sysusers.d" \
		"$tgt/usr/lib/systemd/system-preset" "$tgt/etc/uvdar" "$tgt/usr/bin" \
		"$tgt/lib/modules/6.1.183/updates"
	install -m 0644 "$repo/systemd/uvdar-hps.service" "$tgt/usr/lib/systemd/system/uvdar-hps.service"
	install -m 0644 "$repo/systemd/uvdar-hps.sysusers" "$tgt/usr/lib/sysusers.d/uvdar-hps.conf"
	install -m 0644 "$repo/systemd/uvdar-hps.tmpfiles" "$tgt/usr/lib/tmpfiles.d/uvdar-hps.conf"
	install -m 0644 "$repo/config/uvdar.toml" "$tgt/etc/uvdar/uvdar.toml"
	install -m 0644 "$br/package/chrony/chrony.service" "$tgt/usr/lib/systemd/system/chrony.service"
	install -m 0644 "$br/package/systemd/80-buildroot.preset" "$tgt/usr/lib/systemd/system-preset/"
	# systemd's own presets (the host's copy of systemd's 90-systemd.preset)
	if [[ -f /usr/lib/systemd/system-preset/90-systemd.preset ]]; then
		install -m 0644 /usr/lib/systemd/system-preset/90-systemd.preset "$tgt/usr/lib/systemd/system-preset/"
	fi
	printf 'binary stand-in\n' >"$tgt/usr/bin/uvdar-hps"
	mkdir -p "$tgt/usr/sbin" && printf 'binary stand-in\n' >"$tgt/usr/sbin/chronyd"
	: >"$tgt/lib/modules/6.1.183/updates/uvdar_irq.ko"
	: >"$tgt/lib/modules/6.1.183/updates/u-dma-buf.ko"
	cp -r "$repo/buildroot/board/de10nano/rootfs-overlay/." "$tgt/"

	# Users: the packages' tables as Buildroot collects them, through support/scripts/mkusers.
	local fr=$work/fakeroot.state
	users() {
		# the table as fs/common.mk writes it, without the comment lines
		sed -e 's/^[[:space:]]*//' "$work/pv/PACKAGES_USERS" | grep -v '^#' | grep . >"$work/users.table"
		grep -q '^uvdar 900 uvdar 900 ' "$work/users.table" || { echo "no uvdar line in PACKAGES_USERS"; return 1; }
		(cd "$br" && BR2_CONFIG=$out/.config support/scripts/mkusers "$work/users.table" "$tgt" >"$work/mkusers.sh") || return 1
		if ! grep -q '^uvdar:x:900:900:UVDAR daemon:/var/lib/uvdar:/bin/false$' "$tgt/etc/passwd" ||
			! grep -qE '^i2c:x:[0-9]+:(.*,)?uvdar(,.*)?$' "$tgt/etc/group" ||
			! grep -q '^uvdar:x:900:' "$tgt/etc/group"; then
			grep uvdar "$tgt/etc/passwd" "$tgt/etc/group"
			return 1
		fi
		# mkusers' ownership commands, run under fakeroot as Buildroot runs them.
		fakeroot -s "$fr" -- sh "$work/mkusers.sh"
	}
	expect "buildroot: mkusers creates uvdar (900) in groups uvdar and i2c" users
	# systemd-tmpfiles through Buildroot's fakeroot_tmpfiles.sh, under fakeroot (its rootfs step).
	local tmpf=$br/package/skeleton-init-systemd/fakeroot_tmpfiles.sh
	tmpfiles() {
		fakeroot -i "$fr" -s "$fr" -- sh -c "set -e; HOST_SYSTEMD_TMPFILES=systemd-tmpfiles '$tmpf' '$tgt'
			stat -c '%n %u:%g %a' '$tgt/var/lib/uvdar' '$tgt/var/lib/uvdar/recordings'" >"$work/tmpfiles.out" 2>&1 ||
			{ cat "$work/tmpfiles.out"; return 1; }
		if ! grep -q "var/lib/uvdar 900:900 750$" "$work/tmpfiles.out" ||
			! grep -q "var/lib/uvdar/recordings 900:900 750$" "$work/tmpfiles.out"; then
			cat "$work/tmpfiles.out"
			return 1
		fi
	}
	expect "buildroot: fakeroot_tmpfiles.sh creates /var/lib/uvdar{,/recordings} 0750 uvdar:uvdar" tmpfiles
	# ... and fails the way the issue saw it without the users table.
	no_users() {
		local bare=$work/br-target-bare
		rm -rf "$bare" && cp -a "$tgt" "$bare" && cp "$br/system/skeleton/etc/passwd" "$br/system/skeleton/etc/group" "$bare/etc/"
		! fakeroot -- sh -c "HOST_SYSTEMD_TMPFILES=systemd-tmpfiles '$tmpf' '$bare'" >"$work/tmpfiles-bare.out" 2>&1 &&
			grep -q "Failed to resolve user 'uvdar'" "$work/tmpfiles-bare.out"
	}
	expect "buildroot: without the users table fakeroot_tmpfiles.sh fails (user uvdar)" no_users
	# systemctl preset-all, as Buildroot's systemd package runs it before the rootfs image.
	presets() {
		systemctl --root="$tgt" preset-all >"$work/preset.out" 2>&1 || { cat "$work/preset.out"; return 1; }
		local w
		for w in multi-user.target.wants/uvdar-hps.service multi-user.target.wants/chrony.service \
			local-fs.target.wants/var-lib-uvdar.mount; do
			[[ -L $tgt/etc/systemd/system/$w ]] || { echo "not enabled: $w"; cat "$work/preset.out"; return 1; }
		done
	}
	expect "buildroot: systemctl preset-all enables uvdar-hps, var-lib-uvdar.mount and chrony" presets
	expect "buildroot: post-build.sh accepts the target skeleton" "$board/post-build.sh" "$tgt"

	# post-image.sh with Buildroot's own genimage.sh (and Debian's genimage), on a root file
	# system made from the skeleton above.
	post_image() {
		local bin=$work/br-images
		rm -rf "$bin" "$work/br-build" && mkdir -p "$bin" "$work/br-build"
		local f
		for f in zImage socfpga_cyclone5_de10nano_uvdar.dtb; do printf '%s stand-in\n' "$f" >"$bin/$f"; done
		printf 'SFP-STAND-IN' >"$bin/u-boot-with-spl.sfp"
		cp "$work/boot.scr" "$bin/boot.scr"
		fakeroot -i "$fr" -- mke2fs -q -F -t ext4 -d "$tgt" -L rootfs "$bin/rootfs.ext4" 64M || return 1
		printf 'rbf' >"$work/br.rbf"
		(cd "$br" && BR2_CONFIG=$out/.config BUILD_DIR=$work/br-build BINARIES_DIR=$bin UVDAR_RBF=$work/br.rbf \
			"$board/post-image.sh") || return 1
		[[ -s $bin/sdcard.img ]] || { echo "no sdcard.img"; return 1; }
		# the root partition of the card holds the skeleton: uvdar's passwd line is in it
		debugfs -R 'cat /etc/passwd' "$bin/rootfs.ext4" 2>/dev/null | grep -q '^uvdar:x:900:'
	}
	expect "buildroot: post-image.sh runs support/scripts/genimage.sh into sdcard.img" post_image

	# legal-info of our local packages: licence files saved, sources without build products.
	legal_info() {
		if ! command -v rsync >/dev/null; then
			echo "rsync is not installed (scripts/setup installs it)"
			return 2
		fi
		local vend=$work/vendor/crates
		mkdir -p "$vend" && cp "$repo/Cargo.lock" "$vend.Cargo.lock"
		rm -rf "$out/legal-info" "$out/build/uvdar-hps-0.1.0" "$out/build/uvdar-irq-0.1.0"
		# Buildroot wants its own host-tar (a download) when the host's tar is older than 1.35
		# (Debian 12 has 1.34); the host's tar writes the archive here instead.
		brmake uvdar-hps-legal-info uvdar-irq-legal-info UVDAR_HPS_VENDOR_DIR="$vend" \
			BR2_TAR_HOST_DEPENDENCY= TAR=tar >"$work/legal.out" 2>&1 ||
			{ tail -20 "$work/legal.out"; return 1; }
		local li=$out/legal-info f
		for f in licenses/uvdar-hps-0.1.0/LICENSE-MIT licenses/uvdar-hps-0.1.0/LICENSE-APACHE \
			licenses/uvdar-irq-0.1.0/COPYING sources/uvdar-hps-0.1.0/uvdar-hps-0.1.0.tar.gz \
			sources/uvdar-irq-0.1.0/uvdar-irq-0.1.0.tar.gz; do
			[[ -s $li/$f ]] || { echo "legal-info lacks $f"; find "$li" | head -20; return 1; }
		done
		tar -tzf "$li/sources/uvdar-hps-0.1.0/uvdar-hps-0.1.0.tar.gz" >"$work/legal.list" || return 1
		grep -qx 'uvdar-hps-0.1.0/Cargo.toml' "$work/legal.list" || { echo "no Cargo.toml in the sources"; return 1; }
		if grep -E '^uvdar-hps-0\.1\.0/(target|\.lab|vendor)/' "$work/legal.list" | head -3 | grep .; then
			echo "build products in the sources archive"
			return 1
		fi
		echo "uvdar-hps sources: $(wc -l <"$work/legal.list") entries, $(stat -c %s "$li/sources/uvdar-hps-0.1.0/uvdar-hps-0.1.0.tar.gz") bytes"
	}
	legal_info >"$work.last" 2>&1
	case $? in
	0) ok "buildroot: legal-info saves our licences and sources without target/, .lab/"; cat "$work.last" ;;
	2) echo "skipped: buildroot legal-info ($(cat "$work.last"))" ;;
	*) bad "buildroot: legal-info of uvdar-hps and uvdar-irq"; cat "$work.last" ;;
	esac
}

# ---------------------------------------------------------------------------------------------
# Buildroot itself, offline: $BUILDROOT (a source tree), else the snapshot tarball unpacked once
# into the lab. Every make runs with an empty download directory, and no target it runs needs one.
shared=${UVDAR_SHARED:-$repo/../shared}
br=${BUILDROOT:-}
br_skip=
if [[ -z $br ]]; then
	tarball=$(find "$shared/tools/buildroot" -maxdepth 1 -name 'buildroot-*.tar.xz' 2>/dev/null | sort | tail -n 1)
	if [[ -n $tarball ]]; then
		br=$lab/$(basename "$tarball" .tar.xz)
		if [[ ! -f $br/.unpacked ]]; then
			rm -rf "$br" "$br.tmp" && mkdir -p "$br.tmp" && tar -xJf "$tarball" -C "$br.tmp" &&
				mv "$br.tmp/buildroot" "$br" && rmdir "$br.tmp" && : >"$br/.unpacked"
		fi
	else
		br_skip="no Buildroot: set BUILDROOT=<source tree> or provide $shared/tools/buildroot/buildroot-*.tar.xz"
	fi
elif [[ ! -f $br/Makefile || ! -x $br/support/scripts/mkusers ]]; then
	br_skip="BUILDROOT=$br is not a Buildroot source tree"
fi
if [[ -n $br_skip ]]; then
	echo "skipped: Buildroot checks ($br_skip)"
else
	buildroot_checks
fi

echo "55-buildroot-checks: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
