#!/usr/bin/env bash
# CI step for the distributed system (feature `zenoh`, crates/net): lints and tests exograsp-net,
# exograsp-runtime and the CLI with the feature (the two- and three-process loopback tests in
# crates/cli/tests/zenoh.rs), then runs the independent ROS 2 client: the `eclipse-zenoh` package
# from PyPI (venv under target/) receives the camera node's depth topic and checks every CDR
# `sensor_msgs/msg/Image` bit-exact against the source PNGs, and sees the liveliness tokens.
#
# Env: CARGO_TARGET_DIR (default cargo's; sharing the workspace target reuses every dependency).
set -euo pipefail
cd "$(dirname "$0")/../.."
target="${CARGO_TARGET_DIR:-$PWD/target}"

echo "== zenoh: clippy (--features zenoh)"
cargo clippy -p exograsp-net -p exograsp-runtime -p exograsp --all-targets --features exograsp/zenoh,exograsp-net/zenoh,exograsp-runtime/zenoh -- -D warnings

echo "== zenoh: tests (--features zenoh)"
cargo test -p exograsp-net --features zenoh
cargo test -p exograsp-runtime --features zenoh
cargo test -p exograsp --features zenoh --test zenoh

echo "== zenoh: the ROS 2 client (eclipse-zenoh from PyPI)"
if ! python3 -m venv --help >/dev/null 2>&1; then
    apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
fi
venv="$target/zenoh-venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install -q "eclipse-zenoh==1.*"
cargo build -p exograsp --features zenoh
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$venv/bin/python" crates/net/tests/ros2_client.py "$target/debug/exograsp" fixtures/uois_lab_tabletop "$port"
