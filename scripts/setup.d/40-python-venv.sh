#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Python venv for the recording checks (tests/python): the official MCAP readers `mcap` and
# `mcap-protobuf-support` with their decompressors, and `websockets` for the live-view client
# (tests/live/sdk_client.py). Lives at ${UVDAR_LAB:-<repo>/.lab}/venv.
# Idempotent: does nothing when the venv already imports every package at the pinned versions.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
VENV=$LAB/venv
PKGS=(mcap==1.6.0 mcap-protobuf-support==0.6.0 "protobuf>=5" lz4 zstandard websockets==15.0.1)

check() {
    "$VENV/bin/python" - <<'PY' 2>/dev/null
import importlib.metadata as md
import lz4.frame, zstandard, google.protobuf, mcap.reader, mcap_protobuf.decoder  # noqa: F401
import websockets.sync.client  # noqa: F401
assert md.version("mcap") == "1.6.0" and md.version("mcap-protobuf-support") == "0.6.0"
assert md.version("websockets") == "15.0.1"
PY
}

if [[ -x $VENV/bin/python ]] && check; then
    echo "40-python-venv: $VENV ready"
    exit 0
fi
mkdir -p "$LAB"
if [[ ! -x $VENV/bin/python ]]; then
    # Debian's python3 needs python3-venv for ensurepip; install it if the module is missing.
    if ! python3 -c 'import ensurepip' 2>/dev/null; then
        apt-get -o DPkg::Lock::Timeout=300 install -y --no-install-recommends python3-venv
    fi
    python3 -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "${PKGS[@]}"
check
echo "40-python-venv: installed ${PKGS[*]} into $VENV"
