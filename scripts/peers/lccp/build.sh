#!/usr/bin/env bash
# Builds the PCL supervoxels + LCCP peer: scripts/peers/lccp/build.sh [OUT_DIR]
# (default target/peers/lccp, beside the workspace's other build outputs). Needs a C++17
# compiler, PCL's segmentation module and libpng found by pkg-config (Debian:
# `apt-get install libpcl-dev`). Prints the binary's path.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
out="${1:-$root/target/peers/lccp}"
if ! pkg-config --exists pcl_segmentation pcl_sample_consensus libpng 2>/dev/null; then
  echo "build.sh: PCL (pcl_segmentation, pcl_sample_consensus) or libpng not found by pkg-config;" \
       "install them (Debian: apt-get install libpcl-dev)" >&2
  exit 3
fi
mkdir -p "$out"
# shellcheck disable=SC2046
${CXX:-g++} -std=c++17 -O2 -DNDEBUG -DBOOST_BIND_GLOBAL_PLACEHOLDERS -o "$out/lccp_peer" "$here/lccp_peer.cpp" \
  $(pkg-config --cflags --libs pcl_segmentation pcl_sample_consensus libpng)
echo "$out/lccp_peer"
