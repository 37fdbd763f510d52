"""exograsp.sim: the frames and ground truth `exograsp sim` writes, without the files."""

import json

import numpy as np
import pytest

import exograsp


def _truth(frame):
    t = dict(frame.truth)
    label = t.pop("label")
    return t, label


def test_scenes_are_the_files_of_sim_scenes(cli, tmp_path):
    cli("sim", "scenes", "--count", "2", "--seed", "5", "--width", "160", "--height", "120",
        "--out", tmp_path)
    frames = exograsp.sim.scenes(2, seed=5, width=160, height=120)
    assert [f.origin for f in frames] == ["scene_0000", "scene_0001"]
    for f in frames:
        written = exograsp.load_frame(tmp_path / f"{f.origin}_depth.png", intrinsics=tmp_path / "intrinsics.json")
        np.testing.assert_array_equal(f.depth, written.depth)
        assert f.intrinsics == exograsp.Intrinsics.from_file(tmp_path / "intrinsics.json", frame=f"{f.origin}_depth.png")
        truth, label = _truth(f)
        assert truth == json.loads((tmp_path / f"{f.origin}_gt.json").read_text())
        labels_png = exograsp.load_frame(tmp_path / f"{f.origin}_label.png", intrinsics=tmp_path / "intrinsics.json")
        np.testing.assert_array_equal(label, labels_png.depth)
        assert label.shape == (120, 160) and label.dtype == np.uint16


def test_an_approach_is_the_sequence_of_sim_approach(cli, tmp_path):
    cli("sim", "approach", "--object", "banana", "--frames", "4", "--seed", "2", "--width", "160",
        "--height", "120", "--out", tmp_path)
    frames = exograsp.sim.approach("banana", seed=2, frames=4, width=160, height=120)
    seq = tmp_path / "seq_000_banana"
    assert len(frames) == 4
    for f in frames:
        written = exograsp.load_frame(seq / f"{f.origin}_depth.png", intrinsics=seq / "intrinsics.json")
        np.testing.assert_array_equal(f.depth, written.depth)
        truth, _ = _truth(f)
        assert truth == json.loads((seq / f"{f.origin}_gt.json").read_text())
        assert f.timestamp_s == pytest.approx(truth["sequence"]["time_s"])
    d = exograsp.Detector().detect(frames[-1].depth, frames[-1].intrinsics)
    assert d.status in {"ok", "no_objects", "no_plane", "invalid_frame"}


def test_the_catalogue_has_the_15_objects():
    objs = exograsp.sim.objects()
    assert len(objs) == 15 and ("banana", "seen", objs[[o[0] for o in objs].index("banana")][2]) in objs


def test_bad_simulator_arguments_name_them():
    with pytest.raises(ValueError, match="count: expected at least 1"):
        exograsp.sim.scenes(0)
    with pytest.raises(ValueError, match="object"):
        exograsp.sim.approach("teapot-of-russell")
    with pytest.raises(ValueError, match="width/height"):
        exograsp.sim.scenes(1, width=8)
    with pytest.raises(ValueError, match="protocol"):
        exograsp.sim.approach(protocol="dance")
    with pytest.raises(ValueError, match="frames: applies to"):
        exograsp.sim.approach(protocol="grasp", frames=3)
