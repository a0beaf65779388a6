#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Buildroot post-image script (BR2_ROOTFS_POST_IMAGE_SCRIPT): puts the FPGA bitstream next to
# the other boot files and assembles sdcard.img with genimage.
#
# The bitstream is not built here (Quartus is not part of Buildroot). Give it as
#   make UVDAR_RBF=/path/to/uvdar.rbf        or place it at $BINARIES_DIR/uvdar.rbf
# It must be a raw binary file (.rbf, quartus_cpf -c ... .sof .rbf) for passive parallel
# configuration from the HPS, compressed or not to match the board's MSEL switches (SW10).
set -euo pipefail

board_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
: "${BINARIES_DIR:?post-image.sh runs from Buildroot, which sets BINARIES_DIR}"

rbf=$BINARIES_DIR/uvdar.rbf
if [[ -n ${UVDAR_RBF:-} ]]; then
	[[ -f $UVDAR_RBF ]] || { echo "post-image: UVDAR_RBF=$UVDAR_RBF: no such file" >&2; exit 1; }
	install -m 0644 "$UVDAR_RBF" "$rbf"
fi
if [[ ! -f $rbf ]]; then
	echo "post-image: no FPGA bitstream: pass UVDAR_RBF=/path/to/uvdar.rbf to make" \
		"or copy it to $rbf" >&2
	exit 1
fi

support/scripts/genimage.sh -c "$board_dir/genimage.cfg"
