#!/usr/bin/env python3
"""The RIHS01 type hashes of the messages exograsp publishes, computed by ROS 2's own generator
(rosidl_generator_type_description, on the .msg files converted by rosidl_adapter).

By default from the .msg files of the installed ROS 2 wheels; `--msg-dir PKG=DIR` (repeatable)
takes a package's `msg/` folder from elsewhere (e.g. another distribution's sources), so one
generator can compare distributions:

    python scripts/ros2/type_hashes.py --msg-dir sensor_msgs=/tmp/jazzy/sensor_msgs/msg \\
        --msg-dir std_msgs=/tmp/jazzy/std_msgs/msg \\
        --msg-dir builtin_interfaces=/tmp/jazzy/builtin_interfaces/msg

Prints `type hash` lines; `--expect TYPE=HASH` (repeatable) exits 1 when one differs.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros2_reference  # noqa: E402

TYPES = ["sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo", "sensor_msgs/msg/JointState"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--msg-dir", action="append", default=[], metavar="PKG=DIR")
    ap.add_argument("--expect", action="append", default=[], metavar="TYPE=HASH")
    ap.add_argument("--type", action="append", default=[], help="another pkg/msg/Name")
    args = ap.parse_args()
    dirs = dict(a.split("=", 1) for a in args.msg_dir)
    hashes = ros2_reference.type_hashes(TYPES + args.type, dirs)
    for t in sorted(hashes):
        print(t, hashes[t])
    bad = [e for e in args.expect if hashes.get(e.split("=", 1)[0]) != e.split("=", 1)[1]]
    for e in bad:
        print("FAIL: expected", e, file=sys.stderr)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
