#!/usr/bin/env bash
# Unit, integration and doc tests of the whole workspace on the host (x86_64).
set -euo pipefail
cd "$REPO"
cargo test --workspace --locked --no-fail-fast
