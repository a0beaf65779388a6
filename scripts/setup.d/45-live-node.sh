#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# Node.js and the `@foxglove/ws-protocol` client (with `ws` and `protobufjs`) for the live-view
# test (tests/live/v1_client.mjs), installed with `npm ci` from tests/live/package-lock.json
# into ${UVDAR_LAB:-<repo>/.lab}/live-node. Idempotent: nothing to do when the lock file is
# unchanged since the last install.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
LAB=${UVDAR_LAB:-$ROOT/.lab}
DIR=$LAB/live-node

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    apt-get -o DPkg::Lock::Timeout=300 install -y --no-install-recommends nodejs npm
fi
if [[ -d $DIR/node_modules/@foxglove/ws-protocol ]] &&
    cmp -s "$ROOT/tests/live/package-lock.json" "$DIR/package-lock.json"; then
    echo "45-live-node: $DIR ready (node $(node --version))"
    exit 0
fi
mkdir -p "$DIR"
cp "$ROOT/tests/live/package.json" "$ROOT/tests/live/package-lock.json" "$DIR/"
# --ignore-scripts: protobufjs's postinstall only prints a notice; no package needs a build.
(cd "$DIR" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error)
echo "45-live-node: installed @foxglove/ws-protocol, ws and protobufjs into $DIR (node $(node --version))"
