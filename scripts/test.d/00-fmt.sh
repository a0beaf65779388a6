#!/usr/bin/env bash
# Formatting of every Rust crate (rustfmt.toml).
set -euo pipefail
cd "$REPO"
cargo fmt --all --check
