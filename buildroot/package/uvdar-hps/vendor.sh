#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Vendor the workspace's crates for the offline Buildroot build of uvdar-hps (see
# uvdar-hps.mk). Run it online, once per Cargo.lock change:
#
#   buildroot/package/uvdar-hps/vendor.sh DEST
#
# DEST is what UVDAR_HPS_VENDOR_DIR names, by default <repository>/vendor/crates (git-ignored;
# outside Buildroot's dl/, which `make distclean` removes). It writes DEST (cargo vendor's
# output) and DEST.Cargo.lock (the lock file it matches, which the package compares before
# building).
set -euo pipefail

if [[ $# -ne 1 ]]; then
	echo "usage: $0 DEST   (the default: $0 <repository>/vendor/crates)" >&2
	exit 2
fi
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)
dest=$1
mkdir -p "$(dirname "$dest")"
dest=$(cd "$(dirname "$dest")" && pwd)/$(basename "$dest")

# Vendor into a scratch directory and swap it in, so a failed run keeps the previous copy.
tmp=$(mktemp -d "$dest.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
cargo vendor --quiet --locked --versioned-dirs --manifest-path "$repo/Cargo.toml" "$tmp/vendor" >/dev/null
rm -rf "$dest"
mv "$tmp/vendor" "$dest"
cp "$repo/Cargo.lock" "$dest.Cargo.lock"
echo "vendor.sh: $(find "$dest" -mindepth 1 -maxdepth 1 -type d | wc -l) crates in $dest"
