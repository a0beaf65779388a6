#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Slow check, not part of scripts/test (several minutes on 2 cores): builds uvdar-hps the way
# the Buildroot package does, from the committed tree (git archive HEAD), offline, from the
# crates vendor.sh vendored, with an empty CARGO_HOME, for armv7 with the package's RUSTFLAGS
# and features. It proves the vendored set is complete for the real build (build scripts and
# -sys crates included). Buildroot's own rustc and cross gcc are not used: the host's rustup
# toolchain and Debian's arm-linux-gnueabihf-gcc stand in for them.
#
# usage: test-offline-build.sh [WORKDIR]   (default ${UVDAR_LAB:-<repo>/.lab}/offline-build)
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
work=${1:-${UVDAR_LAB:-$repo/.lab}/offline-build}
rm -rf "$work/src" "$work/cargo-home"
mkdir -p "$work/src" "$work/cargo-home"

start=$(date +%s)
git -C "$repo" archive HEAD | tar -x -C "$work/src"
# vendor.sh of the archived tree, so it vendors for the committed Cargo.lock.
"$work/src/buildroot/package/uvdar-hps/vendor.sh" "$work/vendor"
# What the package's post-rsync hook writes (uvdar-hps.mk).
mkdir -p "$work/src/.cargo"
printf '[source.crates-io]\nreplace-with = "vendored-sources"\n\n[source.vendored-sources]\ndirectory = "%s"\n' \
	"$work/vendor" >"$work/src/.cargo/config.toml"

cd "$work/src/crates/uvdar-hps"
env -u CARGO_TARGET_DIR CARGO_HOME="$work/cargo-home" \
	CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_LINKER=arm-linux-gnueabihf-gcc \
	CC_armv7_unknown_linux_gnueabihf=arm-linux-gnueabihf-gcc \
	AR_armv7_unknown_linux_gnueabihf=arm-linux-gnueabihf-ar \
	CARGO_TARGET_ARMV7_UNKNOWN_LINUX_GNUEABIHF_RUSTFLAGS="-Clink-arg=-Wl,--allow-multiple-definition -Ctarget-cpu=cortex-a9" \
	cargo build --offline --locked --release --no-default-features \
	--target armv7-unknown-linux-gnueabihf --manifest-path Cargo.toml
bin=$work/src/target/armv7-unknown-linux-gnueabihf/release/uvdar-hps
file "$bin"
echo "test-offline-build: ok, $(stat -c %s "$bin") bytes, $(($(date +%s) - start)) s"
