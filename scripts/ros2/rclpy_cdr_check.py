#!/usr/bin/env python3
"""exograsp's CDR messages checked with ROS 2's own code (rclpy, Fast-CDR, rosidl).

    python scripts/ros2/rclpy_cdr_check.py DIR

DIR/cases.json lists messages: `name`, `type` (`pkg/msg/Name`), `dds_name`, `type_hash`, the
payload `file` (exograsp's serialisation, encapsulation header included) and the `fields` the
message was made of (a byte sequence as `{"hex": "…"}`). `crates/net/tests/rclpy.rs` writes
them. For each message:

- rclpy deserialises the payload, and the result equals, field for field, the message built by
  rclpy from `fields`;
- rclpy serialises that message, and its bytes equal the payload's everywhere but the alignment
  padding (computed from the type and the XCDR1 rules; Fast-CDR leaves it uninitialised), where
  the payload must hold zeros; the payload's length is the layout's (rclpy's buffer may run past
  the message's end, see `ros2_reference.compare_outside_padding`: those bytes are reported,
  and rclpy must read its own bytes cut at the message's end into the same message);
- `type_hash` equals the hash rosidl_generator_type_description computes from the `.msg`
  files, and `dds_name` is rmw's DDS name of the type.

rclpy's serialisation, cut at the message's end, is written to DIR/<name>.rclpy.cdr (for exograsp's decoder to read
back). Exit status 0 when everything holds; each failure is printed.
"""

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros2_reference as ref  # noqa: E402


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    from rclpy.serialization import deserialize_message, serialize_message

    d = Path(sys.argv[1])
    cases = json.loads((d / "cases.json").read_text())
    failures = []

    def fail(name, what):
        failures.append(f"{name}: {what}")
        print(f"FAIL: {name}: {what}", flush=True)

    types = sorted({c["type"] for c in cases})
    hashes = ref.type_hashes(types)
    padding_bytes = 0
    tails = []
    for c in cases:
        name = c["name"]
        if c["type_hash"] != hashes.get(c["type"]):
            fail(name, f"type hash {c['type_hash']}, ROS 2's generator gives {hashes.get(c['type'])}")
        if c["dds_name"] != ref.dds_name(c["type"]):
            fail(name, f"DDS name {c['dds_name']}, rmw's is {ref.dds_name(c['type'])}")
        cls = ref.message_class(c["type"])
        expected = ref.fill(cls(), c["fields"])
        ours = (d / c["file"]).read_bytes()
        try:
            decoded = deserialize_message(ours, cls)
        except Exception as e:  # rclpy raises its own error types for a broken payload
            fail(name, f"rclpy cannot deserialise it: {e}")
            continue
        for diff in ref.fields_differ(expected, decoded, c["type"].split("/")[-1]):
            fail(name, f"rclpy reads {diff}")
        reference = serialize_message(expected)
        problems, tail = ref.compare_outside_padding(ours, reference, expected)
        for p in problems:
            fail(name, p)
        padding, length = ref.cdr_padding(expected)
        padding_bytes += len(padding)
        if tail:
            # rclpy's buffer runs past the message: the message alone must still be whole.
            tails.append(f"{name} {tail}")
            try:
                alone = deserialize_message(reference[:length], cls)
                for diff in ref.fields_differ(expected, alone, c["type"].split("/")[-1]):
                    fail(name, f"rclpy's own bytes cut at the message's end read {diff}")
            except Exception as e:
                fail(name, f"rclpy's own bytes cut at the message's end ({length}): {e}")
        (d / f"{name}.rclpy.cdr").write_bytes(reference[:length])
    if failures:
        print(f"{len(failures)} checks failed", flush=True)
        sys.exit(1)
    print(f"ok: {len(cases)} messages ({', '.join(types)}) decode field for field with rclpy and "
          f"equal its serialisation outside {padding_bytes} padding bytes (zeros in exograsp's); "
          f"type hashes equal ROS 2's generator's: "
          + ", ".join(f"{t.split('/')[-1]} {hashes[t]}" for t in types))
    if tails:
        print("rclpy's buffer ran past the message's end (rmw_fastrtps_cpp's size estimate; "
              "not part of the message, which rclpy reads whole without them), bytes: "
              + ", ".join(tails))


if __name__ == "__main__":
    main()
