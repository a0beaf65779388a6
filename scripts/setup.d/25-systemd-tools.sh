#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# systemd-analyze, systemd-sysusers and systemd-tmpfiles for scripts/test.d/20-systemd-verify.sh.
# Debian 12 ships them in the systemd package (no daemon is started by installing it in a container).
set -euo pipefail
# shellcheck source=scripts/lib.sh
. "$(dirname "$0")/../lib.sh"
if ! command -v systemd-analyze >/dev/null 2>&1; then
	apt_install systemd
fi
