#!/usr/bin/env bash
# CI step for the distributed system (feature `zenoh`, crates/net): lints exograsp-net,
# exograsp-runtime and the CLI with the feature and runs exograsp-net's tests with it (the pure
# parts, and the camera publisher and the host's subscriber on loopback in one process).
#
# Env: CARGO_TARGET_DIR (default cargo's; sharing the workspace target reuses every dependency).
set -euo pipefail
cd "$(dirname "$0")/../.."

echo "== zenoh: clippy (--features zenoh)"
cargo clippy -p exograsp-net -p exograsp-runtime -p exograsp --all-targets --features exograsp/zenoh -- -D warnings

echo "== zenoh: tests of exograsp-net (--features zenoh)"
cargo test -p exograsp-net --features zenoh
