#!/usr/bin/env python3
"""Writes the tiny seed inputs in seeds/<target>/ (standard library only).

- bag/tiny.bag: a ROS 1 bag v2.0 as librealsense lays it out (one uncompressed chunk and one LZ4
  chunk), a 4x3 mono16 depth stream, camera info, depth units, two frames;
- db3/tiny.db3: a ROS 2 SQLite bag with the librealsense >= 2.57 topics, two 4x3
  `16UC1; compressedDepth png` frames;
- lz4/*.lz4: LZ4 frames (compressed and stored blocks, with/without content checksum);
- msg/*, png16/*: single messages and a 16-bit PNG.

Run from crates/recording/fuzz: python3 seeds/make_seeds.py
"""
import os
import sqlite3
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
P32 = 2654435761; P2 = 2246822519; P3 = 3266489917; P4 = 668265263; P5 = 374761393
M = 0xFFFFFFFF


def rotl(x, r):
    return ((x << r) | (x >> (32 - r))) & M


def xxh32(data, seed=0):
    n = len(data); i = 0
    if n >= 16:
        v = [(seed + P32 + P2) & M, (seed + P2) & M, seed, (seed - P32) & M]
        while i + 16 <= n:
            for k in range(4):
                lane = struct.unpack_from("<I", data, i + 4 * k)[0]
                v[k] = (rotl((v[k] + lane * P2) & M, 13) * P32) & M
            i += 16
        h = (rotl(v[0], 1) + rotl(v[1], 7) + rotl(v[2], 12) + rotl(v[3], 18)) & M
    else:
        h = (seed + P5) & M
    h = (h + n) & M
    while i + 4 <= n:
        h = (rotl((h + struct.unpack_from("<I", data, i)[0] * P3) & M, 17) * P4) & M
        i += 4
    while i < n:
        h = (rotl((h + data[i] * P5) & M, 11) * P32) & M
        i += 1
    h ^= h >> 15; h = (h * P2) & M; h ^= h >> 13; h = (h * P3) & M; h ^= h >> 16
    return h


def lz4_literals_block(data):
    """One LZ4 block holding only literals (the last sequence of a block)."""
    n = len(data)
    if n < 15:
        return bytes([n << 4]) + data
    out = bytearray([0xF0]); rest = n - 15
    while rest >= 255:
        out.append(255); rest -= 255
    out.append(rest)
    return bytes(out) + data


def lz4_frame(data, stored=False, checksum=True):
    flg = 0b01100000 | (0b100 if checksum else 0)  # version 01, block independence
    bd = 0b01000000  # 64 KB blocks
    desc = bytes([flg, bd])
    hc = (xxh32(desc) >> 8) & 0xFF
    out = bytearray(b"\x04\x22\x4d\x18" + desc + bytes([hc]))
    block = data if stored else lz4_literals_block(data)
    size = len(block) | (0x80000000 if stored else 0)
    out += struct.pack("<I", size) + block + struct.pack("<I", 0)
    if checksum:
        out += struct.pack("<I", xxh32(data))
    return bytes(out)


def png16(w, h, values):
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
    raw = b"".join(b"\x00" + b"".join(struct.pack(">H", values[r * w + c]) for c in range(w))
                   for r in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


W, H = 4, 3
PIXELS = [[(i * 37 + f * 5) % 1200 + (0 if i % 5 else 0) for i in range(W * H)] for f in range(2)]


# ---- ROS 1 ----------------------------------------------------------------------------------
def r1str(s):
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def r1header(seq, sec, nsec):
    return struct.pack("<III", seq, sec, nsec) + r1str("0")


def fields(**kv):
    out = b""
    for k, v in kv.items():
        f = k.encode() + b"=" + v
        out += struct.pack("<I", len(f)) + f
    return out


def record(header, data):
    return struct.pack("<I", len(header)) + header + struct.pack("<I", len(data)) + data


def conn_record(conn, topic, msg_type):
    return record(fields(op=b"\x07", conn=struct.pack("<I", conn), topic=topic.encode()),
                  fields(topic=topic.encode(), type=msg_type.encode()))


def msg_record(conn, t_ns, data):
    return record(fields(op=b"\x02", conn=struct.pack("<I", conn),
                         time=struct.pack("<II", t_ns // 10**9, t_ns % 10**9)), data)


def ros1_image(seq, t_ms, pixels):
    data = b"".join(struct.pack("<H", v) for v in pixels)
    return (r1header(seq, 0, t_ms * 10**6) + struct.pack("<II", H, W) + r1str("mono16")
            + b"\x00" + struct.pack("<I", 2 * W) + struct.pack("<I", len(data)) + data)


def ros1_camera_info():
    k = [2.0, 0.0, 1.5, 0.0, 2.0, 1.0, 0.0, 0.0, 1.0]
    return (r1header(0, 0, 0) + struct.pack("<II", H, W) + r1str("Brown Conrady")
            + struct.pack("<I", 5) + struct.pack("<5d", *([0.0] * 5)) + struct.pack("<9d", *k))


def make_bag():
    base = "/device_0/sensor_0/Depth_0"
    conns = [
        (0, "/file_version", "std_msgs/UInt32", struct.pack("<I", 4)),
        (1, base + "/info", "realsense_msgs/StreamInfo", struct.pack("<I", 10) + r1str("mono16")),
        (2, base + "/info/camera_info", "sensor_msgs/CameraInfo", ros1_camera_info()),
        (3, "/device_0/sensor_0/option/Depth_Units/value", "std_msgs/Float32",
         struct.pack("<f", 0.001)),
    ]
    chunk1 = b""
    for conn, topic, typ, data in conns:
        chunk1 += conn_record(conn, topic, typ) + msg_record(conn, 0, data)
    chunk1 += conn_record(4, base + "/image/data", "sensor_msgs/Image")
    chunk1 += msg_record(4, 0, ros1_image(1, 0, PIXELS[0]))
    chunk2 = msg_record(4, 10**8, ros1_image(2, 100, PIXELS[1]))
    body = record(fields(op=b"\x05", compression=b"none", size=struct.pack("<I", len(chunk1))),
                  chunk1)
    body += record(fields(op=b"\x05", compression=b"lz4", size=struct.pack("<I", len(chunk2))),
                   lz4_frame(chunk2))
    magic = b"#ROSBAG V2.0\n"
    # index_pos = 0: no index section (as in an unclosed recording); read to the end.
    bag_header = record(fields(op=b"\x03", index_pos=struct.pack("<Q", 0),
                               conn_count=struct.pack("<I", 5), chunk_count=struct.pack("<I", 2)),
                        b"")
    return magic + bag_header + body, chunk2


# ---- ROS 2 ----------------------------------------------------------------------------------
def cdr_string_msg(s):
    b = s.encode() + b"\x00"
    return b"\x00\x01\x00\x00" + struct.pack("<I", len(b)) + b


def cdr_compressed(t_ms, pixels):
    out = bytearray(b"\x00\x01\x00\x00")
    out += struct.pack("<iI", 0, t_ms * 10**6)

    def s(x):
        b = x.encode() + b"\x00"
        while (len(out) - 4) % 4:
            out.append(0)
        out.extend(struct.pack("<I", len(b)) + b)
    s("0")
    s("16UC1; compressedDepth png")
    payload = b"\x00" * 12 + png16(W, H, pixels)
    while (len(out) - 4) % 4:
        out.append(0)
    out += struct.pack("<I", len(payload)) + payload
    return bytes(out)


def make_db3(path):
    if os.path.exists(path):
        os.remove(path)
    db = sqlite3.connect(path)
    db.execute("PRAGMA page_size=512")
    db.execute("CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,"
               "serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL)")
    db.execute("CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,"
               "timestamp INTEGER NOT NULL, data BLOB NOT NULL)")
    base = "/device_0/sensor_0/Depth_0"
    topics = [
        (1, "/file_version", "std_msgs/msg/UInt32"),
        (2, base + "/info", "std_msgs/msg/String"),
        (3, base + "/camera_info", "std_msgs/msg/String"),
        (4, "/device_0/sensor_0/option/Depth_Units/value", "std_msgs/msg/String"),
        (5, base + "/image/data/compressedDepth", "sensor_msgs/msg/CompressedImage"),
        (6, base + "/image/metadata", "std_msgs/msg/String"),
    ]
    for tid, name, typ in topics:
        db.execute("INSERT INTO topics VALUES (?,?,?,?,?)", (tid, name, typ, "cdr", ""))
    msgs = [
        (1, 0, b"\x00\x01\x00\x00" + struct.pack("<I", 4)),
        (2, 0, cdr_string_msg("encoding=Z16;fps=10")),
        (3, 0, cdr_string_msg("width=4;height=3;fx=2.000000;ppx=1.500000;fy=2.000000;"
                              "ppy=1.000000;model=Brown Conrady;coeffs=0,0,0,0,0")),
        (4, 0, cdr_string_msg("0.001000")),
    ]
    for f in range(2):
        t = f * 10**8
        msgs.append((5, t, cdr_compressed(f * 100, PIXELS[f])))
        msgs.append((6, t, cdr_string_msg(f"Frame number={f + 1};timestamp={f * 100};"
                                          "depth_units=0.001")))
    db.executemany("INSERT INTO messages(topic_id,timestamp,data) VALUES (?,?,?)", msgs)
    db.execute("CREATE INDEX timestamp_idx ON messages (timestamp ASC)")
    db.commit()
    db.execute("VACUUM")
    db.close()
    return msgs


def write(target, name, data):
    d = os.path.join(HERE, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


if __name__ == "__main__":
    bag, chunk2 = make_bag()
    write("bag", "tiny.bag", bag)
    os.makedirs(os.path.join(HERE, "db3"), exist_ok=True)
    msgs = make_db3(os.path.join(HERE, "db3", "tiny.db3"))
    write("lz4", "literals_checksum.lz4", lz4_frame(chunk2))
    write("lz4", "stored_no_checksum.lz4", lz4_frame(b"hello, bag chunk" * 4, True, False))
    write("msg", "ros1_image", ros1_image(1, 0, PIXELS[0]))
    write("msg", "ros1_camera_info", ros1_camera_info())
    write("msg", "cdr_compressed_depth", msgs[4][2])
    write("png16", "tiny.png", png16(W, H, PIXELS[0]))
