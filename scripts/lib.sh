# shellcheck shell=bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Common settings for scripts/setup, scripts/test and their step scripts (sourced, not run).

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
export REPO
export UVDAR_LAB=${UVDAR_LAB:-$REPO/.lab}
export PATH="$HOME/.cargo/bin:$PATH"
export DEBIAN_FRONTEND=noninteractive
mkdir -p "$UVDAR_LAB"

APT_OPTS=(-o DPkg::Lock::Timeout=300 -o Acquire::Retries=3)

# apt_install PKG...: install the packages that are not installed yet (runs `apt-get update` once).
apt_install() {
	local missing=() p
	for p in "$@"; do
		dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
	done
	[ ${#missing[@]} -eq 0 ] && return 0
	echo "setup: installing ${missing[*]}"
	apt_update_once
	apt-get "${APT_OPTS[@]}" install -y --no-install-recommends "${missing[@]}"
}

apt_update_once() {
	local stamp="$UVDAR_LAB/.apt-updated"
	if [ ! -f "$stamp" ] || [ -n "$(find "$stamp" -mmin +720 2>/dev/null)" ]; then
		apt-get "${APT_OPTS[@]}" update -q
		touch "$stamp"
	fi
}

# Make armhf packages visible to apt (needed for `apt-get download …:armhf`).
ensure_armhf_arch() {
	if ! dpkg --print-foreign-architectures | grep -qx armhf; then
		dpkg --add-architecture armhf
		rm -f "$UVDAR_LAB/.apt-updated"
	fi
}
