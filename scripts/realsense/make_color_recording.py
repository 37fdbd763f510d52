#!/usr/bin/env python3
"""Writes a RealSense recording with a depth AND a colour stream, by librealsense itself.

The frames are real: UOIS lab-tabletop frames (fixtures/uois_lab_tabletop, MIT licence), whose
colour is registered to their depth. To make a colour stream in a colour camera of its own, as a
D435 has, the registered colour is warped into a virtual colour camera 424x240 (a D435 colour
profile) with the D435's field of view (69 x 42 deg) and a depth-to-colour extrinsic like a D435's
(15 mm along x, a 0.3 deg yaw): every depth pixel's point is moved by the extrinsic and projected
into the colour image (nearest point wins); pixels no point reaches take their nearest filled
neighbour's colour. librealsense's align (colour to depth) of the recording therefore gives back,
approximately, the original registered colour, and exograsp's alignment can be checked against
both.

The two streams are played into a librealsense `software_device` and written by librealsense's own
`recorder` (the code path of the RealSense Viewer): pyrealsense2 2.56.5 writes a ROS 1 .bag,
2.59.1 a ROS 2 .db3. Colour frames are stamped 3 ms after their depth frames (a camera's two
sensors are not exposed at the same instant).

Usage (each pyrealsense2 in its own venv; numpy and pillow too):
    python make_color_recording.py OUT.bag [--color-size WxH]   # pyrealsense2==2.56.5.9235
    python make_color_recording.py OUT.db3 [--color-size WxH]   # pyrealsense2==2.59.1.11053
"""

import json
import math
import os
import sys
import time

import numpy as np
import pyrealsense2 as rs
from PIL import Image

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
FIXTURE = os.path.join(ROOT, "fixtures", "uois_lab_tabletop")
FRAMES = ["image_0000", "image_0004", "image_0008"]

# The depth camera: the UOIS intrinsics (640x480).
DEPTH_W, DEPTH_H = 640, 480
DEPTH_K = dict(fx=612.937, fy=613.173, ppx=322.549, ppy=248.158)
# The colour camera: a D435 424x240 colour profile (69.4 x 42.5 deg). `--color-size WxH` makes
# another profile of the same camera (intrinsics scaled), for checks of the alignment's other
# cases (a colour image as large as or larger than the depth image).
COLOR_W, COLOR_H = 424, 240
COLOR_K = dict(fx=308.6, fy=308.9, ppx=211.3, ppy=120.7)
if "--color-size" in sys.argv:
    _w, _h = (int(v) for v in sys.argv[sys.argv.index("--color-size") + 1].split("x"))
    _sx, _sy = _w / COLOR_W, _h / COLOR_H
    COLOR_K = dict(
        fx=COLOR_K["fx"] * _sx,
        fy=COLOR_K["fy"] * _sy,
        ppx=(COLOR_K["ppx"] + 0.5) * _sx - 0.5,
        ppy=(COLOR_K["ppy"] + 0.5) * _sy - 0.5,
    )
    COLOR_W, COLOR_H = _w, _h
# Depth to colour: 15 mm along x, a small yaw, as a D435's factory calibration has.
YAW_RAD = math.radians(0.3)
ROT_ROW_MAJOR = np.array(
    [
        [math.cos(YAW_RAD), 0.0, math.sin(YAW_RAD)],
        [0.0, 1.0, 0.0],
        [-math.sin(YAW_RAD), 0.0, math.cos(YAW_RAD)],
    ]
)
TRANSLATION_M = np.array([0.0148, 0.0001, 0.0004])
DEPTH_UNIT_M = 0.001
FPS = 10
COLOR_DELAY_MS = 3.0


def warp_to_color_camera(depth_mm, rgb):
    """The registered colour as the virtual colour camera would have seen it."""
    v, u = np.nonzero(depth_mm)
    z = depth_mm[v, u].astype(np.float64) * DEPTH_UNIT_M
    x = (u - DEPTH_K["ppx"]) / DEPTH_K["fx"] * z
    y = (v - DEPTH_K["ppy"]) / DEPTH_K["fy"] * z
    p = ROT_ROW_MAJOR @ np.stack([x, y, z]) + TRANSLATION_M[:, None]
    cu = np.rint(p[0] / p[2] * COLOR_K["fx"] + COLOR_K["ppx"]).astype(int)
    cv = np.rint(p[1] / p[2] * COLOR_K["fy"] + COLOR_K["ppy"]).astype(int)
    inside = (cu >= 0) & (cu < COLOR_W) & (cv >= 0) & (cv < COLOR_H)
    out = np.zeros((COLOR_H, COLOR_W, 3), np.uint8)
    zbuf = np.full((COLOR_H, COLOR_W), np.inf)
    order = np.argsort(-p[2][inside])  # far first, near last: the nearest point wins
    cu, cv, src_v, src_u, zz = (a[inside][order] for a in (cu, cv, v, u, p[2]))
    out[cv, cu] = rgb[src_v, src_u]
    zbuf[cv, cu] = zz
    # Holes (no point reached them): the nearest filled pixel's colour, by repeated dilation.
    filled = np.isfinite(zbuf)
    while not filled.all():
        grown = filled.copy()
        for dv, du in ((0, 1), (0, -1), (1, 0), (-1, 0)):
            src = np.roll(filled, (dv, du), axis=(0, 1))
            take = src & ~grown
            out[take] = np.roll(out, (dv, du), axis=(0, 1))[take]
            grown |= take
        filled = grown
    return out


def intrinsics(w, h, k, model):
    i = rs.intrinsics()
    i.width, i.height = w, h
    i.fx, i.fy, i.ppx, i.ppy = k["fx"], k["fy"], k["ppx"], k["ppy"]
    i.model = model
    i.coeffs = [0.0] * 5
    return i


def main():
    out = sys.argv[1]
    if os.path.exists(out):
        sys.exit(f"{out} exists; refusing to overwrite it")
    dev = rs.software_device()
    depth_sensor = dev.add_sensor("Stereo Module")
    color_sensor = dev.add_sensor("RGB Camera")

    dstream = rs.video_stream()
    dstream.type, dstream.index, dstream.uid = rs.stream.depth, 0, 0
    dstream.width, dstream.height, dstream.fps, dstream.bpp = DEPTH_W, DEPTH_H, FPS, 2
    dstream.fmt = rs.format.z16
    dstream.intrinsics = intrinsics(
        DEPTH_W, DEPTH_H, DEPTH_K, rs.distortion.brown_conrady
    )
    depth_profile = depth_sensor.add_video_stream(dstream)

    cstream = rs.video_stream()
    cstream.type, cstream.index, cstream.uid = rs.stream.color, 0, 1
    cstream.width, cstream.height, cstream.fps, cstream.bpp = COLOR_W, COLOR_H, FPS, 3
    cstream.fmt = rs.format.rgb8
    cstream.intrinsics = intrinsics(
        COLOR_W, COLOR_H, COLOR_K, rs.distortion.inverse_brown_conrady
    )
    color_profile = color_sensor.add_video_stream(cstream)

    depth_sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNIT_M)
    ext = rs.extrinsics()
    # librealsense stores rotations column-major.
    ext.rotation = [float(v) for v in ROT_ROW_MAJOR.T.flatten()]
    ext.translation = [float(v) for v in TRANSLATION_M]
    depth_profile.register_extrinsics_to(color_profile, ext)

    recorder = rs.recorder(out, dev)
    depth_sensor.open(depth_profile)
    color_sensor.open(color_profile)
    depth_sensor.start(lambda f: None)
    color_sensor.start(lambda f: None)

    keep = []  # the pixel buffers must outlive the frames handed to librealsense
    for n, name in enumerate(FRAMES):
        depth = np.array(Image.open(os.path.join(FIXTURE, f"{name}_depth.png"))).astype(
            np.uint16
        )
        rgb = np.array(Image.open(os.path.join(FIXTURE, f"{name}_color.jpg")).convert("RGB"))
        color = np.ascontiguousarray(warp_to_color_camera(depth, rgb))
        depth = np.ascontiguousarray(depth)
        keep += [depth, color]
        t_ms = n * 1000.0 / FPS
        for sensor, profile, pixels, bpp, stamp in (
            (depth_sensor, depth_profile, depth, 2, t_ms),
            (color_sensor, color_profile, color, 3, t_ms + COLOR_DELAY_MS),
        ):
            f = rs.software_video_frame()
            f.pixels = pixels
            f.bpp = bpp
            f.stride = pixels.shape[1] * bpp
            f.timestamp = stamp
            f.domain = rs.timestamp_domain.hardware_clock
            f.frame_number = n + 1
            f.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(f)
        time.sleep(0.2)

    time.sleep(0.5)
    depth_sensor.stop()
    color_sensor.stop()
    depth_sensor.close()
    color_sensor.close()
    del recorder
    print(
        json.dumps(
            {
                "file": out,
                "librealsense": rs.__version__ if hasattr(rs, "__version__") else "?",
                "frames": FRAMES,
                "bytes": os.path.getsize(out),
            }
        )
    )


if __name__ == "__main__":
    main()
