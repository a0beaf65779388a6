#!/usr/bin/env bash
# The README's main job and the daemon's steady-state test, both in the release profile (the same
# build as `cargo run --release -p uvdar-hps -- demo`):
#  - the demo, as fast as possible for 5 s of scene, must identify the twin's emitters
#    (--min-recall makes it exit 5 otherwise);
#  - the soak: 3600 frames (60 s at 60 FPS) through the daemon on the stepped twin without a drop,
#    in order, with bounded memory (crates/uvdar-hps/tests/daemon_soak.rs).
set -euo pipefail
cd "$REPO"
out="$UVDAR_LAB/release-demo"
rm -rf "$out"
cargo run --release --locked -p uvdar-hps -- demo --seconds 5 --fast --min-recall 0.9 --out "$out"
ls "$out"/*.mcap >/dev/null
cargo test --release --locked -p uvdar-hps --test daemon_soak -- --ignored
