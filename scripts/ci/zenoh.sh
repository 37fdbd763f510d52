#!/usr/bin/env bash
# CI step for the distributed system (feature `zenoh`, crates/net):
#   - lints exograsp-net, exograsp-runtime and the CLI with the feature;
#   - exograsp-net's tests with it (the pure parts; the camera publisher and the host's
#     subscriber on loopback in one process);
#   - the multi-process tests (crates/cli/tests/zenoh_nodes.rs): camera node + host detect/run
#     against the local runs, camera node + host + glove node on `exograsp virtual-mcu` doing
#     the whole grasp, and the faults (camera node killed, the network cut, glove node killed)
#     with their re-arms;
#   - ROS 2's own code as the reference (Python venv of scripts/ros2/venv.sh: ROS 2's wheels —
#     rclpy, sensor_msgs, rmw_fastrtps_cpp, rosidl's type-description generator — eclipse-zenoh,
#     pypng, xxhash, from PyPI): exograsp-net's `rclpy` test (every message type read by rclpy
#     and equal to its serialisation outside padding, the type hashes ROS 2's generator's) and
#     the independent client scripts/zenoh/ros2_client_check.py (camera, glove node and host
#     over Zenoh; the three topics decoded by rclpy, tokens, QoS and GIDs by rmw_zenoh_cpp's
#     rules) — run by the test `an_independent_python_client_…`.
#
# Env: CARGO_TARGET_DIR (default cargo's; sharing the workspace target reuses every dependency),
# EXOGRASP_ZENOH_PY_DIR (default target/zenoh-py: the venv lives in its venv/),
# EXOGRASP_SKIP_ROS2_CHECKS=1: when the wheels cannot be installed, skip the ROS 2 checks and
# say so instead of failing (without it a failed install fails the step).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
dir="${EXOGRASP_ZENOH_PY_DIR:-$root/target/zenoh-py}"

echo "== zenoh: ROS 2 reference venv (scripts/ros2/venv.sh)"
if bash scripts/ros2/venv.sh "$dir/venv"; then
    export EXOGRASP_ROS2_PYTHON="$dir/venv/bin/python"
    # The tests fail, rather than skip, without it.
    export EXOGRASP_ROS2_REQUIRED=1
elif [[ "${EXOGRASP_SKIP_ROS2_CHECKS:-}" == 1 ]]; then
    echo "== zenoh: SKIPPING the ROS 2 checks (rclpy, the independent client): the wheels did not install and EXOGRASP_SKIP_ROS2_CHECKS=1"
else
    echo "== zenoh: FAILED: the ROS 2 wheels did not install (set EXOGRASP_SKIP_ROS2_CHECKS=1 to skip those checks)" >&2
    exit 1
fi

echo "== zenoh: clippy (--features zenoh)"
cargo clippy -p exograsp-net -p exograsp-runtime -p exograsp --all-targets --features exograsp/zenoh -- -D warnings

# One cargo call for both packages: one feature set, so Zenoh and its dependencies are built once
# (two calls unify features differently and rebuild ~40 crates).
echo "== zenoh: tests of exograsp-net (rclpy among them), the multi-process tests and the Python client (--features zenoh)"
cargo test -p exograsp-net -p exograsp --features exograsp/zenoh --lib --test loopback --test rclpy --test zenoh_nodes
