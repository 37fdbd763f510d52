#!/usr/bin/env bash
# CI step for the distributed system (feature `zenoh`, crates/net):
#   - lints exograsp-net, exograsp-runtime and the CLI with the feature;
#   - exograsp-net's tests with it (the pure parts; the camera publisher and the host's
#     subscriber on loopback in one process);
#   - the multi-process tests (crates/cli/tests/zenoh_nodes.rs): camera node + host detect/run
#     against the local runs, camera node + host + glove node on `exograsp virtual-mcu` doing
#     the whole grasp, and the faults (camera node killed, the network cut, glove node killed)
#     with their re-arms;
#   - the independent Python client (scripts/zenoh/ros2_client_check.py, eclipse-zenoh and pypng
#     from PyPI in a venv under target/): the ROS 2 depth topic bit-exact against the PNGs, the
#     attachments and the liveliness tokens — run by the test `an_independent_python_client_…`.
#
# Env: CARGO_TARGET_DIR (default cargo's; sharing the workspace target reuses every dependency),
# EXOGRASP_ZENOH_PY_DIR (default target/zenoh-py: the venv).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
dir="${EXOGRASP_ZENOH_PY_DIR:-$root/target/zenoh-py}"

if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
    echo "== zenoh: apt-get install python3-venv"
    apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
fi
echo "== zenoh: Python client venv (eclipse-zenoh, pypng from PyPI)"
if ! "$dir/venv/bin/python" -c 'import zenoh, png' 2>/dev/null; then
    python3 -m venv --clear "$dir/venv"
    "$dir/venv/bin/pip" install -q --disable-pip-version-check 'eclipse-zenoh==1.10.2' 'pypng==0.20220715.0'
fi
export EXOGRASP_ZENOH_PYTHON="$dir/venv/bin/python"

echo "== zenoh: clippy (--features zenoh)"
cargo clippy -p exograsp-net -p exograsp-runtime -p exograsp --all-targets --features exograsp/zenoh -- -D warnings

# One cargo call for both packages: one feature set, so Zenoh and its dependencies are built once
# (two calls unify features differently and rebuild ~40 crates).
echo "== zenoh: tests of exograsp-net, the multi-process tests and the Python client (--features zenoh)"
cargo test -p exograsp-net -p exograsp --features exograsp/zenoh --lib --test loopback --test zenoh_nodes
