#!/usr/bin/env bash
# CI step for the `realsense` feature: installs librealsense 2.56.5 from the pyrealsense2 wheel
# (scripts/realsense/setup.sh: apt only for missing libusb-1.0-0 / python3-venv / pkg-config,
# everything else under the prefix), then lints and tests exograsp-recording with the feature.
# The tests play the fixture .bag through librealsense's own playback device and require every
# frame to equal the pure-Rust reader's bit for bit. No camera is needed.
#
# Env: EXOGRASP_REALSENSE_PREFIX (default target/realsense-2.56.5), CARGO_TARGET_DIR (default
# cargo's; sharing the workspace target reuses every dependency built without the feature).
set -euo pipefail
cd "$(dirname "$0")/../.."

prefix="${EXOGRASP_REALSENSE_PREFIX:-$PWD/target/realsense-2.56.5}"
echo "== realsense: librealsense 2.56.5 into $prefix"
bash scripts/realsense/setup.sh "$prefix" >/dev/null
# shellcheck source=/dev/null
source "$prefix/env.sh"

echo "== realsense: clippy (--features realsense)"
cargo clippy -p exograsp-recording --all-targets --features realsense -- -D warnings

echo "== realsense: tests (--features realsense)"
cargo test -p exograsp-recording --features realsense
