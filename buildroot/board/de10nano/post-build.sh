#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Buildroot post-build script (BR2_ROOTFS_POST_BUILD_SCRIPT), run with the target directory as
# $1 before the root filesystem image is made. It only checks: the image must not be
# assembled without the pieces the daemon needs at boot, which Buildroot itself would not
# notice (a kernel module package can build nothing and still succeed).
set -euo pipefail

target=${1:?usage: post-build.sh TARGET_DIR}
fail=0

need() {
	if [[ -z $(find "$target/$1" -name "$2" -print -quit 2>/dev/null) ]]; then
		echo "post-build: $2 missing under /$1" >&2
		fail=1
	fi
}

need lib/modules uvdar_irq.ko
need lib/modules u-dma-buf.ko
need usr/bin uvdar-hps
need etc/uvdar uvdar.toml
need usr/lib/systemd/system uvdar-hps.service
need usr/lib/sysusers.d uvdar-hps.conf
need usr/lib/tmpfiles.d uvdar-hps.conf
need etc/modules-load.d uvdar.conf
need etc/udev/rules.d 60-uvdar.rules
# wall-clock time from the flight computer (ROS stamps)
need usr/sbin chronyd
need etc chrony.conf

exit "$fail"
