#!/usr/bin/env python3
"""librealsense's own colour-to-depth alignment of a recording, as the reference exograsp's
alignment (crates/recording/src/align.rs) is tested against.

Reads every frame of RECORDING (.bag or .db3) with librealsense's playback device
(`context.load_device`, `set_real_time(False)`), with the recorded intrinsics, extrinsics and
depth units; pushes the frames in timestamp order into a software device with that calibration,
whose `rs.syncer` pairs them into framesets (reading the playback device through a pipeline
instead drops the first framesets nondeterministically); aligns every frameset with
`rs.align(rs.stream.depth)` and writes, per depth frame number N, into OUT_DIR:

- `aligned_NNNNNN.png`: the aligned colour (8-bit RGB, depth's size; black where librealsense wrote
  nothing);
- `source_NNNNNN.png` (only with --index): which colour pixel each depth pixel took, as a 16-bit
  RGB PNG: R = column + 1, G = row + 1, B = 0; 0 = none. To find it, the same frames are aligned
  again with every colour frame replaced by a coordinate-coded one (each pixel holds its own
  column and row).

and `reference.json` (librealsense version, frames, which files).

Usage: python align_reference.py RECORDING OUT_DIR [--index]
(pyrealsense2, numpy and pillow installed; pyrealsense2 2.56.5 reads .bag, 2.59.1 reads both.)
"""

import json
import os
import sys
import time

import numpy as np
import pyrealsense2 as rs
from PIL import Image


def read_recording(path):
    """Every frame librealsense's playback device reads from `path`, with the streams'
    calibration: (frames, depth profile, colour profile, depth units). Each frame is
    (timestamp_ms, stream, frame_number, pixels)."""
    ctx = rs.context()
    dev = ctx.load_device(path)
    playback = dev.as_playback()
    playback.set_real_time(False)
    frames = []

    def keep(f):
        p = f.get_profile()
        frames.append(
            (f.get_timestamp(), p.stream_type(), f.get_frame_number(), np.asanyarray(f.get_data()).copy())
        )

    profiles = {}
    units = None
    sensors = dev.query_sensors()
    for s in sensors:
        ps = [p for p in s.get_stream_profiles() if p.stream_type() in (rs.stream.depth, rs.stream.color)]
        for p in ps:
            profiles[p.stream_type()] = p.as_video_stream_profile()
        if any(p.stream_type() == rs.stream.depth for p in ps):
            units = s.as_depth_sensor().get_depth_scale()
        if ps:
            s.open(ps)
            s.start(keep)
    # Playback starts with the sensors and stops at the end of the file.
    started = time.monotonic()
    seen_playing = False
    while time.monotonic() - started < 60:
        status = playback.current_status()
        seen_playing |= status == rs.playback_status.playing
        if status == rs.playback_status.stopped and (seen_playing or time.monotonic() - started > 5):
            break
        time.sleep(0.05)
    for s in sensors:
        try:
            s.stop()
            s.close()
        except RuntimeError:
            pass
    frames.sort(key=lambda f: (f[0], f[1] != rs.stream.depth))
    dp, cp = profiles[rs.stream.depth], profiles[rs.stream.color]
    calib = {
        "depth": (dp.width(), dp.height(), dp.fps(), dp.get_intrinsics()),
        "color": (cp.width(), cp.height(), cp.fps(), cp.get_intrinsics()),
        "depth_to_color": dp.get_extrinsics_to(cp),
        "depth_units": units,
    }
    return frames, calib


def align_frames(frames, calib, replace_color=None):
    """librealsense's rs.align(rs.stream.depth) of the framesets its syncer makes of `frames`
    (pushed in timestamp order into a software device with the recording's calibration):
    {depth frame number: (aligned colour, colour frame number)}."""
    dev = rs.software_device()

    def stream(kind, uid, p, bpp, fmt):
        s = rs.video_stream()
        s.type, s.index, s.uid = kind, 0, uid
        (s.width, s.height, s.fps, s.intrinsics), s.bpp, s.fmt = p, bpp, fmt
        return s

    ds = dev.add_sensor("Stereo Module")
    cs = dev.add_sensor("RGB Camera")
    dprof = ds.add_video_stream(stream(rs.stream.depth, 0, calib["depth"], 2, rs.format.z16))
    cprof = cs.add_video_stream(stream(rs.stream.color, 1, calib["color"], 3, rs.format.rgb8))
    ds.add_read_only_option(rs.option.depth_units, calib["depth_units"])
    dprof.register_extrinsics_to(cprof, calib["depth_to_color"])
    sync = rs.syncer(16)
    ds.open(dprof)
    cs.open(cprof)
    ds.start(sync)
    cs.start(sync)
    align = rs.align(rs.stream.depth)
    keep = []
    out = {}

    def drain():
        while True:
            ok, fs = sync.try_wait_for_frames(300)
            if not ok:
                return
            d, c = fs.get_depth_frame(), fs.get_color_frame()
            if os.environ.get("ALIGN_REFERENCE_DEBUG"):
                print("frameset", [(str(f.get_profile().stream_type()), f.get_frame_number()) for f in fs], file=sys.stderr)
            if d and c and d.get_frame_number() not in out and d.get_frame_number() != 2**64 - 1:
                a = align.process(fs).get_color_frame()
                out[d.get_frame_number()] = (np.asanyarray(a.get_data()).copy(), c.get_frame_number())

    # librealsense's syncer hands on the first frames it sees alone (it does not know yet that
    # another stream is coming): a warm-up pair one period before the first, left out of the
    # output, lets every recorded pair through.
    first = {k: (t, p) for t, k, n, p in reversed(frames)}
    period_ms = 1000.0 / calib["depth"][2]
    warm_up = [(first[k][0] - period_ms, k, -1, first[k][1]) for k in (rs.stream.depth, rs.stream.color)]
    for t, kind, n, pixels in warm_up + frames:
        if kind == rs.stream.color and replace_color is not None:
            pixels = replace_color
        pixels = np.ascontiguousarray(pixels)
        keep.append(pixels)
        sensor, prof, bpp = (ds, dprof, 2) if kind == rs.stream.depth else (cs, cprof, 3)
        f = rs.software_video_frame()
        f.pixels, f.bpp, f.stride = pixels, bpp, pixels.shape[1] * bpp
        f.timestamp, f.domain, f.frame_number = t, rs.timestamp_domain.hardware_clock, n
        f.profile = prof.as_video_stream_profile()
        sensor.on_video_frame(f)
    drain()
    ds.stop()
    cs.stop()
    ds.close()
    cs.close()
    return out


def coordinate_image(w, h):
    """Each pixel holds its own column and row (R, G: low bytes; B: 0x80 | high bits)."""
    yy, xx = np.mgrid[0:h, 0:w]
    code = np.zeros((h, w, 3), np.uint8)
    code[..., 0] = xx & 0xFF
    code[..., 1] = yy & 0xFF
    code[..., 2] = 0x80 | (xx >> 8) | ((yy >> 8) << 4)
    return code


def decode_index(aligned):
    """Column + 1 and row + 1 of the colour pixel each depth pixel took (0 = none)."""
    r, g, b = (aligned[..., i].astype(np.uint16) for i in range(3))
    taken = (b & 0x80) != 0
    col = r | ((b & 0x0F) << 8)
    row = g | (((b >> 4) & 0x07) << 8)
    out = np.zeros(aligned.shape, np.uint16)
    out[..., 0] = np.where(taken, col + 1, 0)
    out[..., 1] = np.where(taken, row + 1, 0)
    return out


def write_png16_rgb(path, a):
    import zlib
    import struct

    h, w, _ = a.shape
    # Filter "Up" (type 2) on every row: the maps change little from row to row.
    rows = a.astype(">u2").reshape(h, -1).view(np.uint8)
    up = rows.copy()
    up[1:] = rows[1:] - rows[:-1]
    raw = b"".join(b"\x02" + up[y].tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    src, out_dir = args
    os.makedirs(out_dir, exist_ok=True)
    frames, calib = read_recording(src)
    files = {}
    for n, (img, cn) in sorted(align_frames(frames, calib).items()):
        name = f"aligned_{n:06d}.png"
        Image.fromarray(img).save(os.path.join(out_dir, name), optimize=True)
        files[n] = {"aligned": name, "color_frame_number": cn}
    if "--index" in sys.argv:
        code = coordinate_image(calib["color"][0], calib["color"][1])
        for n, (img, _) in sorted(align_frames(frames, calib, code).items()):
            name = f"source_{n:06d}.png"
            write_png16_rgb(os.path.join(out_dir, name), decode_index(img))
            files.setdefault(n, {})["source"] = name
    ref = {
        "recording": os.path.basename(src),
        "librealsense": getattr(rs, "__version__", None),
        "align": "rs.align(rs.stream.depth)",
        "depth_units": calib["depth_units"],
        "depth_to_color": {
            "rotation": list(calib["depth_to_color"].rotation),
            "translation": list(calib["depth_to_color"].translation),
        },
        "frames_read": [[t, str(k), n] for t, k, n, _ in frames],
        "frames": {str(k): v for k, v in sorted(files.items())},
    }
    with open(os.path.join(out_dir, "reference.json"), "w") as f:
        json.dump(ref, f, indent=1)
        f.write("\n")
    print(json.dumps(ref))


if __name__ == "__main__":
    main()
