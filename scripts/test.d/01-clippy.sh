#!/usr/bin/env bash
# Lints of the whole workspace, every target, warnings are errors.
set -euo pipefail
cd "$REPO"
cargo clippy --workspace --all-targets --locked -- -D warnings
