#!/usr/bin/env python3
"""An independent ROS 2 / rmw_zenoh client of `exograsp node camera`.

Starts `exograsp node camera` on a PNG frame folder (listening on a free loopback port, scouting
off), subscribes with the `eclipse-zenoh` Python package to the node's ROS 2 depth topic as
rmw_zenoh_cpp lays it out, and checks, with no exograsp code:

- the data key: `<domain>/<topic>/sensor_msgs::msg::dds_::Image_/RIHS01_<Jazzy's type hash>`;
- each sample's CDR `sensor_msgs/msg/Image` (decoded here: encapsulation, header, height, width,
  encoding `16UC1`, is_bigendian, step, data) is bit-exact the source PNG (read with pypng);
- each sample's attachment (rmw_zenoh: sequence number int64, source timestamp int64 ns, the
  16-byte publisher GID with its length): sequence numbers 1, 2, 3, … with none missing,
  timestamps within the run, one GID per publisher, the image's and the camera_info's distinct;
- the `@ros2_lv/...` liveliness tokens of the node (`NN`) and of its image publisher (`MP`, with
  the topic, type, hash and QoS).

Exit status 0 when every check holds; the failures are printed otherwise.

    python scripts/zenoh/ros2_client_check.py --exograsp target/debug/exograsp \
        --frames fixtures/uois_lab_tabletop
"""

import argparse
import glob
import os
import socket
import struct
import subprocess
import sys
import threading
import time

import png
import zenoh

# sensor_msgs/msg/Image's type hash in ROS 2 Jazzy (`ros2 interface` / rosidl's RIHS01).
IMAGE_HASH = "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"
IMAGE_TYPE = "sensor_msgs::msg::dds_::Image_"
INFO_TYPE = "sensor_msgs::msg::dds_::CameraInfo_"


class Cdr:
    """A little-endian XCDR1 reader (alignment counted from after the 4-byte encapsulation)."""

    def __init__(self, buf):
        if len(buf) < 4:
            raise ValueError("CDR: shorter than its encapsulation header")
        if buf[0:2] != b"\x00\x01":
            raise ValueError(f"CDR: expected CDR_LE encapsulation 00 01, got {buf[0:2].hex()}")
        self.b = memoryview(buf)[4:]
        self.at = 0

    def align(self, n):
        self.at += (-self.at) % n

    def u8(self):
        v = self.b[self.at]
        self.at += 1
        return v

    def u32(self):
        self.align(4)
        (v,) = struct.unpack_from("<I", self.b, self.at)
        self.at += 4
        return v

    def i32(self):
        self.align(4)
        (v,) = struct.unpack_from("<i", self.b, self.at)
        self.at += 4
        return v

    def string(self):
        n = self.u32()
        raw = bytes(self.b[self.at:self.at + n])
        self.at += n
        if n == 0 or raw[-1] != 0:
            raise ValueError("CDR string without its terminating NUL")
        return raw[:-1].decode("utf-8")

    def octets(self):
        n = self.u32()
        raw = bytes(self.b[self.at:self.at + n])
        if len(raw) != n:
            raise ValueError(f"CDR sequence of {n} bytes cut at {len(raw)}")
        self.at += n
        return raw


def decode_image(payload):
    r = Cdr(payload)
    sec, nanosec = r.i32(), r.u32()
    frame_id = r.string()
    height, width = r.u32(), r.u32()
    encoding = r.string()
    is_bigendian = r.u8()
    step = r.u32()
    data = r.octets()
    return dict(sec=sec, nanosec=nanosec, frame_id=frame_id, height=height, width=width,
                encoding=encoding, is_bigendian=is_bigendian, step=step, data=data)


def decode_attachment(a):
    if a is None:
        raise ValueError("no attachment")
    if len(a) != 33 or a[16] != 16:
        raise ValueError(f"attachment: expected 33 bytes (i64, i64, 16, 16-byte GID), got {len(a)}")
    seq, ts = struct.unpack_from("<qq", a, 0)
    return seq, ts, bytes(a[17:33])


def read_png(path):
    w, h, rows, info = png.Reader(filename=path).read()
    if info["bitdepth"] != 16 or info["planes"] != 1:
        raise ValueError(f"{path}: expected 16-bit grey, got {info}")
    out = bytearray()
    for row in rows:
        out += struct.pack(f"<{w}H", *row)
    return w, h, bytes(out)


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--exograsp", required=True, help="the exograsp binary (built with --features zenoh)")
    ap.add_argument("--frames", required=True, help="a frame folder of 16-bit depth PNGs")
    ap.add_argument("--fps", default="4")
    ap.add_argument("--timeout-s", type=float, default=120.0)
    args = ap.parse_args()

    pngs = sorted(glob.glob(os.path.join(args.frames, "*_depth.png")))
    if not pngs:
        sys.exit(f"{args.frames}: no *_depth.png")
    expected = [read_png(p) for p in pngs]
    failures = []

    def check(ok, what):
        if not ok:
            failures.append(what)
            print("FAIL:", what, flush=True)

    port = free_port()
    t_start_ns = time.time_ns()
    node = subprocess.Popen(
        [args.exograsp, "node", "camera", "--source", f"dir:{args.frames}", "--fps", args.fps,
         "--listen", f"tcp/127.0.0.1:{port}", "--wait-subscriber"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{port}"]')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/gossip/enabled", "false")
        session = zenoh.open(conf)

        lock = threading.Lock()
        images, infos = [], []
        done = threading.Event()

        def on_image(sample):
            with lock:
                images.append((str(sample.key_expr), sample.payload.to_bytes(),
                               sample.attachment.to_bytes() if sample.attachment is not None else None))
                if len(images) >= len(expected):
                    done.set()

        def on_info(sample):
            with lock:
                infos.append((str(sample.key_expr),
                              sample.attachment.to_bytes() if sample.attachment is not None else None))

        # The type hash is not assumed in the subscription: the key seen is checked below.
        sub = session.declare_subscriber(f"0/exograsp/camera/depth/image_raw/{IMAGE_TYPE}/*", on_image)
        sub_info = session.declare_subscriber(f"0/exograsp/camera/depth/camera_info/{INFO_TYPE}/*", on_info)

        # The graph, while the node is up: wait for the first image, then ask for the tokens.
        deadline = time.time() + args.timeout_s
        while time.time() < deadline:
            with lock:
                if images:
                    break
            if node.poll() is not None:
                break
            time.sleep(0.02)
        tokens = []
        for reply in session.liveliness().get("@ros2_lv/0/**", timeout=10.0):
            if reply.ok is not None:
                tokens.append(str(reply.ok.key_expr))
        done.wait(max(0.0, deadline - time.time()))
        node_out, node_err = node.communicate(timeout=args.timeout_s)
        sub.undeclare()
        sub_info.undeclare()
        session.close()
    finally:
        if node.poll() is None:
            node.kill()
    t_end_ns = time.time_ns()

    check(node.returncode == 0, f"the camera node exited {node.returncode}: {node_err}")
    print(f"received {len(images)} images, {len(infos)} camera infos; {len(tokens)} ROS tokens", flush=True)
    check(len(images) == len(expected), f"{len(images)} images, {len(expected)} PNGs")

    # Keys.
    keys = {k for k, _, _ in images}
    check(keys == {f"0/exograsp/camera/depth/image_raw/{IMAGE_TYPE}/{IMAGE_HASH}"},
          f"image key {keys}")

    # Images, bit-exact, in order.
    gids = set()
    for i, ((_, payload, att), (w, h, data)) in enumerate(zip(images, expected)):
        try:
            m = decode_image(payload)
        except (ValueError, struct.error, IndexError) as e:
            check(False, f"image {i}: CDR: {e}")
            continue
        check((m["width"], m["height"]) == (w, h), f"image {i}: {m['width']}x{m['height']}, PNG {w}x{h}")
        check(m["encoding"] == "16UC1", f"image {i}: encoding {m['encoding']}")
        check(m["is_bigendian"] == 0, f"image {i}: is_bigendian {m['is_bigendian']}")
        check(m["step"] == 2 * w, f"image {i}: step {m['step']}")
        check(m["frame_id"] == "exograsp_depth_optical_frame", f"image {i}: frame_id {m['frame_id']}")
        check(m["data"] == data, f"image {i}: the depth differs from {pngs[i]}")
        try:
            seq, ts, gid = decode_attachment(att)
        except ValueError as e:
            check(False, f"image {i}: {e}")
            continue
        check(seq == i + 1, f"image {i}: sequence number {seq}, expected {i + 1}")
        check(t_start_ns <= ts <= t_end_ns, f"image {i}: source timestamp {ts} outside the run")
        gids.add(gid)
    check(len(gids) == 1 and gids != {bytes(16)}, f"image GIDs {gids}")
    info_gids = set()
    for k, att in infos:
        try:
            info_gids.add(decode_attachment(att)[2])
        except ValueError as e:
            check(False, f"camera_info: {e}")
        check(k.startswith(f"0/exograsp/camera/depth/camera_info/{INFO_TYPE}/RIHS01_"), f"camera_info key {k}")
    check(len(info_gids) == 1 and not (info_gids & gids), f"camera_info GIDs {info_gids} vs {gids}")

    # Liveliness tokens: the node, and its image publisher (topic, type, hash, default QoS).
    node_tok = [t for t in tokens if t.endswith("/NN/%/%exograsp/exograsp_camera")]
    pub_tok = [t for t in tokens
               if "/MP/%/%exograsp/exograsp_camera/%exograsp%camera%depth%image_raw/" in t
               and t.endswith(f"/{IMAGE_TYPE}/{IMAGE_HASH}/::,:,:,:,,")]
    check(len(node_tok) == 1, f"node token: {tokens}")
    check(len(pub_tok) == 1, f"image publisher token: {tokens}")
    if node_tok and pub_tok:
        zid = node_tok[0].split("/")[2]
        check(pub_tok[0].split("/")[2] == zid, "node and publisher tokens of one session")
    for t in node_tok + pub_tok:
        print("token:", t)

    if failures:
        print(f"{len(failures)} checks failed", flush=True)
        sys.exit(1)
    print(f"ok: {len(images)} images bit-exact, attachments, key and tokens as rmw_zenoh lays them out")


if __name__ == "__main__":
    main()
