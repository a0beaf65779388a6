#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# uvdar_irq in real kernels: Debian's armmp kernel under qemu-system-arm -M virt and
# -M vexpress-a9 (about 1.5 min on 2 cores); see kmod/test/run.
set -uo pipefail
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}
exec "$REPO/kmod/test/run"
