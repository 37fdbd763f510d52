#!/usr/bin/env python3
"""An independent ROS 2 / rmw_zenoh client of exograsp's nodes, built on ROS 2's own code.

Starts, on free loopback ports with scouting off, `exograsp virtual-mcu` (a board on a pty),
`exograsp node glove` on it, a host (`exograsp run --source zenoh… --actuator zenoh…`) and
`exograsp node camera` playing a PNG frame folder: the host arms the glove node and commands it
until the stream ends, so all three ROS 2 topics flow. It subscribes with the `eclipse-zenoh` package to the keys rmw_zenoh_cpp would use
and checks, with no exograsp code (ROS 2's rules from rclpy, rosidl and rmw_zenoh_cpp's sources,
in scripts/ros2/ros2_reference.py):

- keys `<domain>/<topic>/<DDS type name>/<RIHS01 hash>`, the hash computed by ROS 2's generator
  (rosidl_generator_type_description) from the .msg files;
- every sample deserialised by rclpy (Fast-CDR on the real sensor_msgs types):
  `Image` bit-exact against the PNGs (read with pypng), `16UC1`, step, frame id; `CameraInfo`
  against the folder's camera_params.json (K, P, R = I, plumb_bob, D = 0) with the stamp of the
  image of the same frame; `JointState` the glove's one joint, 0..180; and each equal to rclpy's
  own serialisation of the message outside the alignment padding;
- each attachment decoded by Zenoh's own serialiser (`zenoh.ext`, as rmw_zenoh_cpp's zenoh-cpp
  writes it: int64 sequence number, int64 source timestamp, 16-byte GID): sequence numbers 1, 2,
  3, … per publisher, timestamps within the run, and the GID equal to the one rmw_zenoh_cpp's
  graph gives the publisher: XXH3-128 (PyPI `xxhash`) of its liveliness token as rmw_zenoh
  rebuilds it;
- the `@ros2_lv/…` liveliness tokens parsed by rmw_zenoh_cpp's rules (field order, every part
  non-empty, QoS decoded with its default_qos()): both nodes (`NN`) and the three publishers
  (`MP`) with topic, type and hash, every publisher's QoS RELIABLE, VOLATILE, KEEP_LAST with depth
  `--depth` (the documented 10), liveliness AUTOMATIC, infinite deadline / lifespan / lease —
  and still VOLATILE under the defaults of rmw_zenoh before its PR #521 (TRANSIENT_LOCAL);
- what `ros2 topic info -v` prints for each publisher (rclpy's TopicEndpointInfo), shown.

Exit status 0 when every check holds; the failures are printed otherwise.

    python scripts/zenoh/ros2_client_check.py --exograsp target/debug/exograsp \\
        --frames fixtures/uois_lab_tabletop
"""

import argparse
import glob
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

import png
import zenoh
import zenoh.ext

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "ros2"))
import ros2_reference as ref  # noqa: E402

NS = "/exograsp"
TOPICS = {
    # topic (relative to the namespace): (type, node)
    "camera/depth/image_raw": ("sensor_msgs/msg/Image", "exograsp_camera"),
    "camera/depth/camera_info": ("sensor_msgs/msg/CameraInfo", "exograsp_camera"),
    "glove/servo_command": ("sensor_msgs/msg/JointState", "exograsp_glove"),
}
DEPTH_FRAME_ID = "exograsp_depth_optical_frame"
SERVO_JOINT = "exograsp_glove_servo"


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


def decode_attachment(raw):
    """rmw_zenoh_cpp's AttachmentData, read with Zenoh's own deserialiser; the bytes must be
    exactly what Zenoh's serialiser writes for those three values."""
    if raw is None:
        raise ValueError("no attachment (rmw_zenoh_cpp drops such a sample)")
    t = tuple[zenoh.ext.Int64, zenoh.ext.Int64, bytes]
    seq, ts, gid = zenoh.ext.z_deserialize(t, zenoh.ZBytes(raw))
    again = zenoh.ext.z_serialize((zenoh.ext.Int64(seq), zenoh.ext.Int64(ts), gid)).to_bytes()
    if again != raw:
        raise ValueError(f"attachment of {len(raw)} bytes is not Zenoh's serialisation of "
                         f"(int64, int64, 16 bytes), which has {len(again)}")
    if len(gid) != 16:
        raise ValueError(f"a GID of {len(gid)} bytes, rmw's is 16")
    return seq, ts, gid


class Procs:
    """The exograsp processes, each one's output kept."""

    def __init__(self, exe):
        self.exe = exe
        self.procs = {}

    def start(self, name, *args):
        p = subprocess.Popen([self.exe, *args], stdin=subprocess.DEVNULL,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.procs[name] = p
        return p

    def finish(self, name, interrupt, timeout_s=30):
        """Waits for a process (after SIGINT when `interrupt`); its exit status and output."""
        p = self.procs[name]
        if interrupt and p.poll() is None:
            p.send_signal(signal.SIGINT)
        try:
            so, se = p.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
            so, se = p.communicate()
            se += f"\n(killed: still running {timeout_s} s after the end)"
        return p.returncode, so, se

    def kill_all(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.communicate()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--exograsp", required=True, help="the exograsp binary (built with --features zenoh)")
    ap.add_argument("--frames", required=True, help="a frame folder of 16-bit depth PNGs and camera_params.json")
    ap.add_argument("--fps", default="4")
    ap.add_argument("--depth", type=int, default=10, help="the history depth the publishers document")
    ap.add_argument("--joint-states", type=int, default=5, help="the fewest JointState samples expected")
    ap.add_argument("--timeout-s", type=float, default=120.0)
    args = ap.parse_args()

    pngs = sorted(glob.glob(os.path.join(args.frames, "*_depth.png")))
    if not pngs:
        sys.exit(f"{args.frames}: no *_depth.png")
    expected = [read_png(p) for p in pngs]
    cam = json.load(open(os.path.join(args.frames, "camera_params.json")))
    hashes = ref.type_hashes(sorted({t for t, _ in TOPICS.values()}))
    failures = []

    def check(ok, what):
        if not ok:
            failures.append(what)
            print("FAIL:", what, flush=True)
        return ok

    cam_port, glove_port = free_port(), free_port()
    procs = Procs(args.exograsp)
    samples = {t: [] for t in TOPICS}
    lock = threading.Lock()
    t_start_ns = time.time_ns()
    session = None
    tokens = []
    results = {}
    try:
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("connect/endpoints",
                          json.dumps([f"tcp/127.0.0.1:{cam_port}", f"tcp/127.0.0.1:{glove_port}"]))
        # Endpoints not listening yet are retried in the background.
        conf.insert_json5("connect/timeout_ms", "-1")
        conf.insert_json5("connect/exit_on_failure", "false")
        conf.insert_json5("connect/retry", "{ period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2 }")
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("scouting/gossip/enabled", "false")
        session = zenoh.open(conf)
        subs = []
        for topic, (ty, _) in TOPICS.items():
            def on(sample, topic=topic):
                att = sample.attachment.to_bytes() if sample.attachment is not None else None
                with lock:
                    samples[topic].append((str(sample.key_expr), sample.payload.to_bytes(), att))
            # The type hash is not assumed in the subscription: the keys seen are checked below.
            key = f"0/{NS.strip('/')}/{topic}/{ref.dds_name(ty)}/*"
            subs.append(session.declare_subscriber(key, on))

        # The board, the glove node and the host first; the host waits for the camera's first
        # frame, then arms the glove node and commands it at every control step (the servo
        # command topic), until the camera's stream ends.
        mcu = procs.start("virtual-mcu", "virtual-mcu", "--events")
        pty = mcu.stdout.readline().strip()
        if not pty.startswith("/dev/"):
            raise RuntimeError(f"virtual-mcu printed `{pty}`, not its pty path")
        procs.start("glove node", "node", "glove", "--actuator", f"serial:{pty}",
                    "--listen", f"tcp/127.0.0.1:{glove_port}")
        procs.start("host", "run",
                    "--source", f"zenoh?connect=tcp/127.0.0.1:{cam_port}&timeout_ms=60000",
                    "--actuator", f"zenoh?connect=tcp/127.0.0.1:{glove_port}&timeout_ms=60000")
        procs.start("camera node", "node", "camera", "--source", f"dir:{args.frames}",
                    "--fps", args.fps, "--wait-subscriber", "--listen", f"tcp/127.0.0.1:{cam_port}")

        deadline = time.time() + args.timeout_s
        graph_read = False
        while time.time() < deadline:
            with lock:
                n = {t: len(v) for t, v in samples.items()}
            if not graph_read and n["camera/depth/image_raw"] and n["glove/servo_command"]:
                # The graph, while every node is up.
                for reply in session.liveliness().get("@ros2_lv/0/**", timeout=10.0):
                    if reply.ok is not None:
                        tokens.append(str(reply.ok.key_expr))
                graph_read = True
            if procs.procs["host"].poll() is not None and procs.procs["camera node"].poll() is not None:
                break  # the stream ended: the camera node and the host are done
            if procs.procs["glove node"].poll() is not None or mcu.poll() is not None:
                break
            time.sleep(0.05)
        check(mcu.poll() is None, "virtual-mcu exited before the end")
        for name in ("camera node", "host"):
            results[name] = procs.finish(name, interrupt=False, timeout_s=5)
        time.sleep(0.3)  # the glove node's last commands
        results["glove node"] = procs.finish("glove node", interrupt=True)
        for s in subs:
            s.undeclare()
    finally:
        procs.kill_all()
        if session is not None:
            session.close()
    t_end_ns = time.time_ns()

    for name, (code, _, se) in results.items():
        check(code == 0, f"{name} exited {code}: {se[-3000:]}")
    check(tokens != [], "no liveliness token read while images and joint states flowed")
    with lock:
        got = {t: list(v) for t, v in samples.items()}
    print("received " + ", ".join(f"{len(v)} {t}" for t, v in got.items())
          + f"; {len(tokens)} ROS 2 tokens", flush=True)

    publishers = check_tokens(tokens, hashes, args.depth, check)
    check_images(got["camera/depth/image_raw"], expected, pngs, hashes, check)
    check_camera_info(got["camera/depth/camera_info"], got["camera/depth/image_raw"], cam,
                      len(expected), hashes, check)
    check_joint_states(got["glove/servo_command"], args.joint_states, t_start_ns, t_end_ns,
                       hashes, check)
    check_attachments(got, publishers, t_start_ns, t_end_ns, check)

    if failures:
        print(f"{len(failures)} checks failed", flush=True)
        sys.exit(1)
    print(f"ok: {len(got['camera/depth/image_raw'])} images ({len(expected)} PNGs) bit-exact, "
          f"{len(got['camera/depth/camera_info'])} camera infos, "
          f"{len(got['glove/servo_command'])} joint states, read by rclpy and equal to its "
          "serialisation outside padding; keys, attachments, GIDs and tokens as rmw_zenoh_cpp "
          "reads them")


def key_of(topic, ty, hashes):
    return f"0/{NS.strip('/')}/{topic}/{ref.dds_name(ty)}/{hashes[ty]}"


def decode(payload, ty, what, check):
    """rclpy's reading of a payload, and its own serialisation compared outside padding."""
    from rclpy.serialization import deserialize_message, serialize_message
    cls = ref.message_class(ty)
    try:
        m = deserialize_message(payload, cls)
    except Exception as e:  # rclpy raises its own error types for a broken payload
        check(False, f"{what}: rclpy cannot deserialise it: {e}")
        return None
    problems, _ = ref.compare_outside_padding(payload, serialize_message(m), m)
    for p in problems:
        check(False, f"{what}: {p}")
    return m


def check_tokens(tokens, hashes, depth, check):
    """The graph as rmw_zenoh_cpp reads it; the publishers' parsed tokens by topic."""
    parsed = []
    for t in tokens:
        try:
            parsed.append((t, ref.parse_token(t)))
        except ref.TokenError as e:
            check(False, f"rmw_zenoh would reject the token: {e}")
    nodes = {(p["namespace"], p["node"]): p for _, p in parsed if p["entity"] == "NN"}
    for node in {n for _, n in TOPICS.values()}:
        check((NS, node) in nodes, f"no NN token of {NS}/{node}: {tokens}")
    publishers = {}
    pre_521 = dict(ref.rmw_zenoh_default_qos(), durability=1)  # TRANSIENT_LOCAL before PR #521
    for topic, (ty, node) in TOPICS.items():
        full = f"{NS}/{topic}"
        mine = [(t, p) for t, p in parsed if p["entity"] == "MP" and p["topic"] == full]
        if not check(len(mine) == 1, f"{len(mine)} MP tokens of {full}: {tokens}"):
            continue
        t, p = mine[0]
        publishers[topic] = p
        check(p["type"] == ref.dds_name(ty), f"{full}: type {p['type']}")
        check(p["type_hash"] == hashes[ty], f"{full}: hash {p['type_hash']}, ROS 2's {hashes[ty]}")
        check((p["namespace"], p["node"]) == (NS, node), f"{full}: node {p['namespace']}/{p['node']}")
        check((NS, node) in nodes and nodes[(NS, node)]["zid"] == p["zid"],
              f"{full}: the publisher and its node are of one session")
        q = p["qos_decoded"]
        inf = (9223372036, 854775807)
        want = {"reliability": 1, "durability": 2, "history": 1, "depth": depth, "liveliness": 1,
                "deadline": inf, "lifespan": inf, "lease": inf}
        check(q == want, f"{full}: QoS {q} (from `{p['qos']}`), expected {want}")
        old = ref.decode_qos(p["qos"], pre_521)
        check(old["durability"] == 2, f"{full}: durability {old['durability']} under the "
              "defaults before rmw_zenoh PR #521 (the token leaves it to the default)")
        print(f"token: {t}")
        print(f"  rebuilt by rmw_zenoh: {ref.rebuild_token(p)}")
        print("  `ros2 topic info -v` shows:")
        print("    " + "\n    ".join(topic_info(p).split("\n")))
    for t, p in parsed:
        if p["entity"] == "NN" and (p["namespace"], p["node"]) in {(NS, n) for _, n in TOPICS.values()}:
            print(f"token: {t}")
    return publishers


def topic_info(p):
    from rclpy.topic_endpoint_info import TopicEndpointInfo, TopicEndpointTypeEnum
    from rclpy.type_hash import TypeHash
    version, value = p["type_hash"].split("_", 1)
    pkg_type = p["type"].replace("::dds_::", "::").rstrip("_").replace("::", "/")
    return str(TopicEndpointInfo(
        node_name=p["node"], node_namespace=p["namespace"], topic_type=pkg_type,
        topic_type_hash=TypeHash(version=int(version[4:]), value=bytes.fromhex(value)),
        endpoint_type=TopicEndpointTypeEnum.PUBLISHER,
        endpoint_gid=list(ref.gid(ref.rebuild_token(p))), qos_profile=ref.qos_profile(p["qos_decoded"])))


def check_images(images, expected, pngs, hashes, check):
    ty = TOPICS["camera/depth/image_raw"][0]
    check(len(images) == len(expected), f"{len(images)} images, {len(expected)} PNGs")
    keys = {k for k, _, _ in images}
    check(keys == {key_of("camera/depth/image_raw", ty, hashes)}, f"image keys {keys}")
    for i, (_, payload, _) in enumerate(images):
        m = decode(payload, ty, f"image {i}", check)
        if m is None:
            continue
        w, h, data = expected[i % len(expected)]
        check((m.width, m.height) == (w, h), f"image {i}: {m.width}x{m.height}, PNG {w}x{h}")
        check(m.encoding == "16UC1", f"image {i}: encoding {m.encoding}")
        check(m.is_bigendian == 0, f"image {i}: is_bigendian {m.is_bigendian}")
        check(m.step == 2 * w, f"image {i}: step {m.step}")
        check(m.header.frame_id == DEPTH_FRAME_ID, f"image {i}: frame_id {m.header.frame_id}")
        check(bytes(m.data) == data, f"image {i}: the depth differs from {pngs[i % len(pngs)]}")


def check_camera_info(infos, images, cam, n_frames, hashes, check):
    ty = TOPICS["camera/depth/camera_info"][0]
    check(len(infos) == n_frames, f"{len(infos)} camera infos, {n_frames} frames")
    keys = {k for k, _, _ in infos}
    check(keys == {key_of("camera/depth/camera_info", ty, hashes)}, f"camera_info keys {keys}")
    from rclpy.serialization import deserialize_message
    image_stamps = [deserialize_message(p, ref.message_class("sensor_msgs/msg/Image")).header.stamp
                    for _, p, _ in images]
    fx, fy, cx, cy = cam["fx"], cam["fy"], cam["x_offset"], cam["y_offset"]
    for i, (_, payload, _) in enumerate(infos):
        m = decode(payload, ty, f"camera_info {i}", check)
        if m is None:
            continue
        what = f"camera_info {i}"
        check((m.width, m.height) == (cam["img_width"], cam["img_height"]),
              f"{what}: {m.width}x{m.height}")
        check(m.distortion_model == "plumb_bob" and list(m.d) == [0.0] * 5, f"{what}: D {m.d}")
        check(list(m.k) == [fx, 0, cx, 0, fy, cy, 0, 0, 1], f"{what}: K {list(m.k)}")
        check(list(m.r) == [1, 0, 0, 0, 1, 0, 0, 0, 1], f"{what}: R {list(m.r)}")
        check(list(m.p) == [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0], f"{what}: P {list(m.p)}")
        check((m.binning_x, m.binning_y) == (0, 0), f"{what}: binning")
        r = m.roi
        check((r.x_offset, r.y_offset, r.height, r.width, r.do_rectify) == (0, 0, 0, 0, False),
              f"{what}: roi {r}")
        check(m.header.frame_id == DEPTH_FRAME_ID, f"{what}: frame_id {m.header.frame_id}")
        if i < len(image_stamps):
            check(m.header.stamp == image_stamps[i], f"{what}: stamp {m.header.stamp}, the "
                  f"image's {image_stamps[i]}")


def check_joint_states(states, wanted, t0_ns, t1_ns, hashes, check):
    ty = TOPICS["glove/servo_command"][0]
    check(len(states) >= wanted, f"{len(states)} joint states, at least {wanted} expected")
    keys = {k for k, _, _ in states}
    check(keys <= {key_of("glove/servo_command", ty, hashes)} and keys, f"joint state keys {keys}")
    for i, (_, payload, _) in enumerate(states):
        m = decode(payload, ty, f"joint state {i}", check)
        if m is None:
            continue
        what = f"joint state {i}"
        check(list(m.name) == [SERVO_JOINT], f"{what}: names {list(m.name)}")
        check(len(m.position) == 1 and 0 <= m.position[0] <= 180, f"{what}: position {list(m.position)}")
        check(len(m.velocity) == 0 and len(m.effort) == 0, f"{what}: velocity / effort")
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        check(t0_ns <= stamp <= t1_ns, f"{what}: stamp {stamp} outside the run")


def check_attachments(got, publishers, t0_ns, t1_ns, check):
    gids = {}
    for topic, items in got.items():
        seqs, mine = [], set()
        for i, (_, _, att) in enumerate(items):
            try:
                seq, ts, gid = decode_attachment(att)
            except (ValueError, zenoh.ext.ZDeserializeError) as e:
                check(False, f"{topic} {i}: {e}")
                continue
            seqs.append(seq)
            mine.add(gid)
            check(t0_ns <= ts <= t1_ns, f"{topic} {i}: source timestamp {ts} outside the run")
        check(seqs == list(range(1, len(seqs) + 1)), f"{topic}: sequence numbers {seqs[:12]}…")
        check(len(mine) == 1, f"{topic}: {len(mine)} GIDs")
        if len(mine) == 1 and topic in publishers:
            gid = next(iter(mine))
            graph = ref.gid(ref.rebuild_token(publishers[topic]))
            check(gid == graph, f"{topic}: the samples' GID {gid.hex()}, the graph's "
                  f"(XXH3-128 of the rebuilt token) {graph.hex()}")
            gids[topic] = gid
    check(len(set(gids.values())) == len(gids), f"publisher GIDs not distinct: {gids}")


if __name__ == "__main__":
    main()
