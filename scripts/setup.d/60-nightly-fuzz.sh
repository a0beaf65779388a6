#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
# The nightly toolchain for the libFuzzer targets in fuzz/ (scripts/fuzz, docs/fuzzing.md).
# Idempotent.
set -euo pipefail
if rustup toolchain list | grep -q '^nightly'; then
    echo "nightly-fuzz: nightly toolchain present"
    exit 0
fi
rustup toolchain install nightly --profile minimal
