"""An independent ROS 2 client of the camera node: the `eclipse-zenoh` package from PyPI, no exograsp code.

It starts `exograsp node camera` on the UOIS frame folder, subscribes to the depth topic the way an
`rmw_zenoh_cpp` subscription does (`<domain>/<topic>/<type>/<hash>` with a wildcard hash), decodes each
CDR `sensor_msgs/msg/Image` by hand and checks it bit-exact against the source PNG (decoded here with zlib),
checks the rmw_zenoh attachment (sequence number, timestamp, 16-byte GID), and lists the liveliness
tokens of the ROS graph (`@ros2_lv/<domain>/**`): the node and its publishers.

    python ros2_client.py EXOGRASP_BINARY FRAME_DIR PORT
"""

import os
import struct
import subprocess
import sys
import threading
import time
import zlib

import zenoh

IMAGE_TYPE = "sensor_msgs::msg::dds_::Image_"
IMAGE_HASH = "RIHS01_d31d41a9a4c4bc8eae9be757b0beed306564f7526c88ea6a4588fb9582527d47"
INFO_TYPE = "sensor_msgs::msg::dds_::CameraInfo_"


def png16(path):
    """A 16-bit grey, non-interlaced PNG as (width, height, list of values)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", path
    pos, idat = 8, b""
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert (depth, colour, interlace) == (16, 0, 0), (path, depth, colour, interlace)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride, bpp = w * 2, 2
    out, prev = bytearray(), bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1 : (y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pr = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pr) & 255
            else:
                assert f == 0, f
        out += line
        prev = line
    return w, h, list(struct.unpack(">%dH" % (w * h), bytes(out)))


class Cdr:
    """Little-endian plain CDR after the 4-byte encapsulation header."""

    def __init__(self, b):
        assert b[:4] == b"\x00\x01\x00\x00", b[:4]
        self.b, self.p = b, 4

    def align(self, n):
        self.p += (n - (self.p - 4) % n) % n

    def u8(self):
        v = self.b[self.p]
        self.p += 1
        return v

    def u32(self):
        self.align(4)
        (v,) = struct.unpack_from("<I", self.b, self.p)
        self.p += 4
        return v

    def i32(self):
        self.align(4)
        (v,) = struct.unpack_from("<i", self.b, self.p)
        self.p += 4
        return v

    def string(self):
        n = self.u32()
        s = self.b[self.p : self.p + n]
        self.p += n
        assert s[-1:] == b"\x00"
        return s[:-1].decode()

    def octets(self):
        n = self.u32()
        s = self.b[self.p : self.p + n]
        self.p += n
        return s


def decode_image(b):
    r = Cdr(b)
    sec, nsec, frame_id = r.i32(), r.u32(), r.string()
    height, width, encoding, big, step = r.u32(), r.u32(), r.string(), r.u8(), r.u32()
    data = r.octets()
    assert r.p == len(b), (r.p, len(b))
    assert encoding == "16UC1" and big == 0 and step == 2 * width, (encoding, big, step)
    return (sec, nsec, frame_id), width, height, list(struct.unpack("<%dH" % (width * height), data))


def main():
    exe, frames_dir, port = sys.argv[1], sys.argv[2], int(sys.argv[3])
    pngs = sorted(f for f in os.listdir(frames_dir) if f.endswith("_depth.png"))
    expected = [png16(os.path.join(frames_dir, f)) for f in pngs]
    endpoint = "tcp/127.0.0.1:%d" % port

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", '["%s"]' % endpoint)
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")

    node = subprocess.Popen(
        [exe, "node", "camera", "--source", "dir:" + frames_dir, "--fps", "5", "--listen", endpoint,
         "--wait-subscriber", "--codec", "rvl"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    got, attachments, lock = [], [], threading.Lock()
    done = threading.Event()

    def on_image(sample):
        with lock:
            got.append((str(sample.key_expr), bytes(sample.payload.to_bytes())))
            att = sample.attachment
            attachments.append(bytes(att.to_bytes()) if att is not None else None)
            if len(got) == len(expected):
                done.set()

    try:
        with zenoh.open(conf) as session:
            sub = session.declare_subscriber("0/exograsp/camera/depth/image_raw/%s/*" % IMAGE_TYPE, on_image)
            # The graph, as rmw_zenoh's graph cache sees it.
            tokens = set()
            deadline = time.time() + 20
            while time.time() < deadline and not any("/MP/" in t for t in tokens):
                for reply in session.liveliness().get("@ros2_lv/0/**", timeout=2.0):
                    if reply.ok is not None:
                        tokens.add(str(reply.ok.key_expr))
                time.sleep(0.2)
            assert done.wait(60), "received %d of %d images" % (len(got), len(expected))
            sub.undeclare()
    finally:
        node.terminate()
        out, err = node.communicate(timeout=20)

    zid = None
    for (key, payload), want, att in zip(got, expected, attachments):
        assert key.endswith(IMAGE_HASH), key
        (sec, nsec, frame_id), w, h, values = decode_image(payload)
        assert (w, h) == want[:2], ((w, h), want[:2])
        assert values == want[2], "depth differs from the PNG"
        assert frame_id == "exograsp_depth_optical_frame", frame_id
        assert att is not None and len(att) == 33 and att[16] == 16, att
    seqs = [struct.unpack_from("<q", a, 0)[0] for a in attachments]
    assert seqs == list(range(1, len(expected) + 1)), seqs
    stamps = [struct.unpack_from("<q", a, 8)[0] for a in attachments]
    assert all(abs(s / 1e9 - time.time()) < 600 for s in stamps), stamps
    node_tokens = [t for t in tokens if "/NN/" in t]
    pubs = [t for t in tokens if "/MP/" in t]
    assert any(t.endswith("/NN/%/%exograsp/exograsp_camera") for t in node_tokens), tokens
    assert any("/%exograsp%camera%depth%image_raw/" + IMAGE_TYPE + "/" + IMAGE_HASH + "/" in t for t in pubs), pubs
    assert any("/%exograsp%camera%depth%camera_info/" + INFO_TYPE + "/" for t in pubs), pubs
    print("ros2 client: %d images bit-exact against the PNGs; tokens: %s" % (len(got), sorted(tokens)))


if __name__ == "__main__":
    main()
