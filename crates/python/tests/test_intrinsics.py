"""exograsp.Intrinsics from every form, and their errors."""

import json

import pytest

import exograsp
from conftest import UOIS


def test_the_uois_forms_agree():
    a = exograsp.Intrinsics.from_file(UOIS / "camera_params.json")
    b = exograsp.Intrinsics.from_file(UOIS / "intrinsics.json")
    assert (a.fx, a.fy, a.cx, a.cy, a.width, a.height) == (612.937, 613.173, 322.549, 248.158, 640, 480)
    assert (b.fx, b.fy, b.cx, b.cy, b.width, b.height) == (a.fx, a.fy, a.cx, a.cy, a.width, a.height)
    assert b.depth_unit_m == 0.001 and b.invalid == [0]


def test_a_shared_file_picks_the_entry_of_a_frame(tmp_path):
    entries = [
        {"files": "a_*.png", "width": 640, "height": 480, "fx": 600, "fy": 600, "cx": 320, "cy": 240},
        {"files": "b_*.png", "width": 320, "height": 240, "fx": 300, "fy": 300, "cx": 160, "cy": 120},
    ]
    p = tmp_path / "i.json"
    p.write_text(json.dumps(entries))
    assert exograsp.Intrinsics.from_file(p, frame="b_0001.png").width == 320
    assert exograsp.Intrinsics.from_dict(entries, frame="a_7.png").width == 640
    with pytest.raises(ValueError, match=r"2 intrinsics entries .*pass frame=NAME"):
        exograsp.Intrinsics.from_file(p)
    with pytest.raises(ValueError, match="c.png"):
        exograsp.Intrinsics.from_file(p, frame="c.png")


def test_realsense_open3d_and_plain_forms():
    rs = {"width": 640, "height": 480, "ppx": 321.0, "ppy": 241.0, "fx": 610.0, "fy": 611.0,
          "model": "brown_conrady", "coeffs": [0, 0, 0, 0, 0], "depth_scale": 0.001}
    i = exograsp.Intrinsics.from_dict(rs)
    assert (i.cx, i.cy, i.depth_unit_m) == (321.0, 241.0, 0.001)
    o3d = {"width": 640, "height": 480, "intrinsic_matrix": [610.0, 0, 0, 0, 611.0, 0, 321.0, 241.0, 1]}
    j = exograsp.Intrinsics.from_json(json.dumps(o3d))
    assert (j.fx, j.fy, j.cx, j.cy) == (610.0, 611.0, 321.0, 241.0)
    k = exograsp.Intrinsics(fx=610.0, fy=611.0, cx=321.0, cy=241.0, width=640, height=480)
    assert j == k
    assert exograsp.Intrinsics.from_dict(k.to_dict()) == k


def test_scaling_keeps_the_camera():
    k = exograsp.Intrinsics(fx=600.0, fy=600.0, cx=319.5, cy=239.5, width=640, height=480)
    h = k.scaled_to(320, 240)
    assert (h.width, h.height, h.fx, h.cx) == (320, 240, 300.0, 159.5)


def test_bad_intrinsics_name_the_field():
    with pytest.raises(exograsp.InvalidInputError, match="invalid intrinsics `fx`: expected a finite value > 0, got -1"):
        exograsp.Intrinsics(fx=-1, fy=600, cx=320, cy=240, width=640, height=480)
    with pytest.raises(ValueError, match="width/height"):
        exograsp.Intrinsics(fx=600, fy=600, cx=320, cy=240, width=0, height=480)
    with pytest.raises(ValueError, match="depth_unit_m"):
        exograsp.Intrinsics(fx=600, fy=600, cx=320, cy=240, width=640, height=480, depth_unit_m=0)
    with pytest.raises(ValueError, match="<dict>"):
        exograsp.Intrinsics.from_dict({"fx": 600})
    with pytest.raises(ValueError, match="not valid JSON"):
        exograsp.Intrinsics.from_json("{")


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(exograsp.NotFoundError, match="missing.json: cannot read"):
        exograsp.Intrinsics.from_file(tmp_path / "missing.json")
    with pytest.raises(FileNotFoundError):
        exograsp.load_frame(tmp_path / "missing.png")
