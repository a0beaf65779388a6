#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# The board binary as the unprivileged `uvdar` user in a QEMU guest (-M virt, Debian 12's 6.1
# armmp, the real uvdar_irq module with level lines) with the unit's device policy, the twin
# standing for the FPGA inside the guest; SIGKILL between a record and its re-arm, then a
# restart that reaches `running`. See tests/qemu/run-daemon. Warm: about 2 min on 2 cores
# (the board binary's armv7 build is shared with 45-dma-qemu; the twin build is extra).
set -uo pipefail
REPO=${REPO:-$(cd "$(dirname "$0")/../.." && pwd)}
exec "$REPO/tests/qemu/run-daemon"
