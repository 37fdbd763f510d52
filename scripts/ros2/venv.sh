#!/usr/bin/env bash
# Makes (or checks) the Python venv of exograsp's ROS 2 checks: ROS 2's wheels from PyPI
# (rclpy, sensor_msgs, rmw_fastrtps_cpp, rosidl's type-description generator), eclipse-zenoh,
# pypng and xxhash, pinned in scripts/ros2/requirements.txt.
#
#   bash scripts/ros2/venv.sh DIR      # DIR/bin/python is then the Python of the checks
#
# An existing venv that imports everything and has the pinned versions is kept. Fails (exit 1,
# saying why) when the wheels cannot be installed: no silent fallback.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
dir="${1:?usage: venv.sh DIR}"
req="$here/requirements.txt"

usable() {
    [[ -x "$dir/bin/python" ]] || return 1
    "$dir/bin/python" - "$req" <<'EOF' 2>/dev/null
import sys
from importlib.metadata import version
for line in open(sys.argv[1]):
    line = line.split("#")[0].strip()
    if line:
        name, want = line.split("==")
        if version(name) != want:
            sys.exit(1)
import rclpy.serialization, sensor_msgs.msg, rosidl_generator_type_description  # noqa
import rosidl_adapter.msg, zenoh, zenoh.ext, png, xxhash  # noqa
EOF
}

if usable; then
    echo "ros2 venv: $dir (up to date)"
    exit 0
fi
if ! python3 -c 'import venv, ensurepip' 2>/dev/null; then
    echo "ros2 venv: python3 has no venv/ensurepip; apt-get install python3-venv"
    apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null
fi
echo "ros2 venv: installing $(grep -cv '^\s*\(#\|$\)' "$req") pinned packages into $dir"
python3 -m venv --clear "$dir"
if ! "$dir/bin/pip" install -q --disable-pip-version-check -r "$req"; then
    echo "ros2 venv: FAILED: pip could not install $req into $dir" >&2
    exit 1
fi
if ! usable; then
    echo "ros2 venv: FAILED: $dir does not import rclpy / sensor_msgs / the generator / zenoh / png / xxhash at the pinned versions" >&2
    exit 1
fi
echo "ros2 venv: $dir ready"
