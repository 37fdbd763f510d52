"""exograsp.Detector / Detection: equality with the CLI's JSON, the array paths, bad inputs."""

import json
import threading

import numpy as np
import pytest

import exograsp
from conftest import UOIS, without_timing

FRAMES = sorted(UOIS.glob("image_*_depth.png"))


def test_the_bundled_frames_are_there():
    assert len(FRAMES) == 9


def test_detect_gives_the_cli_json_on_the_uois_frames(cli):
    lines = cli("detect", UOIS)
    assert len(lines) == len(FRAMES)
    det = exograsp.Detector()
    statuses = set()
    for line in lines:
        f = exograsp.load_frame(line["frame"])
        d = det.detect(f.depth, f.intrinsics, frame=line["frame"])
        assert without_timing(d.to_dict()) == without_timing(line)
        assert list(d.to_dict()) == list(line)  # same keys in the same order
        statuses.add(d.status)
    assert "ok" in statuses


def test_to_json_is_the_cli_line_but_for_the_times(cli):
    line = cli("detect", FRAMES[2])[0]
    f = exograsp.load_frame(FRAMES[2])
    d = exograsp.Detector().detect(f.depth, f.intrinsics, frame=line["frame"])
    assert without_timing(json.loads(d.to_json())) == without_timing(line)


def test_overrides_give_the_cli_json_of_the_same_set(cli):
    line = cli("detect", "--set", "prosac.tau_mm=8", "--set", "cloud.decimation=3", FRAMES[7])[0]
    f = exograsp.load_frame(FRAMES[7])
    for det in (
        exograsp.Detector(prosac_tau_mm=8, cloud_decimation=3),
        exograsp.Detector({"prosac": {"tau_mm": 8}, "cloud.decimation": 3}),
    ):
        d = det.detect(f.depth, f.intrinsics, frame=line["frame"])
        assert without_timing(d.to_dict()) == without_timing(line)


def test_a_config_file_is_read_as_the_cli_reads_it(cli, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[prosac]\ntau_mm = 6.5\n[target]\nrule = \"optical_axis\"\n")
    line = cli("detect", "--config", cfg, FRAMES[4])[0]
    f = exograsp.load_frame(FRAMES[4])
    d = exograsp.Detector(config=cfg).detect(f.depth, f.intrinsics, frame=line["frame"])
    assert without_timing(d.to_dict()) == without_timing(line)
    assert exograsp.Detector(config=str(cfg)).config["target"]["rule"] == "optical_axis"


def test_an_array_made_in_numpy_gives_the_npy_file_result(cli, tmp_path):
    f = exograsp.load_frame(FRAMES[0])
    depth = np.array(f.depth)  # a fresh array owned by NumPy
    np.save(tmp_path / "frame.npy", depth)
    (tmp_path / "frame.json").write_text(json.dumps(f.intrinsics.to_dict()))
    line = cli("detect", tmp_path / "frame.npy")[0]
    d = exograsp.Detector().detect(depth, exograsp.Intrinsics.from_file(tmp_path / "frame.json"))
    assert without_timing(d.to_dict()) == dict(without_timing(line), frame=None)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_float_metres_are_quantised_as_the_cli_quantises_a_float_npy(cli, tmp_path, dtype):
    f = exograsp.load_frame(FRAMES[3])
    metres = f.depth.astype(dtype) * dtype(0.001)
    metres[f.depth == 0] = np.nan
    np.save(tmp_path / "m.npy", metres)
    intr = tmp_path / "m.json"
    intr.write_text(json.dumps({k: v for k, v in f.intrinsics.to_dict().items() if k != "depth_unit_m"}))
    line = cli("detect", "--intrinsics", intr, tmp_path / "m.npy")[0]
    d = exograsp.Detector().detect(metres, exograsp.Intrinsics.from_file(intr))
    assert without_timing(d.to_dict()) == dict(without_timing(line), frame=None)
    assert d.status == "ok"


def test_labels_are_the_cli_label_image(cli, tmp_path):
    cli("detect", "--labels-out", tmp_path, FRAMES[2])
    png = tmp_path / (FRAMES[2].stem + "_labels.png")
    # The label PNG is 16-bit like a depth PNG: read it as one (values unchanged).
    from_cli = exograsp.load_frame(png, intrinsics=UOIS / "camera_params.json").depth
    f = exograsp.load_frame(FRAMES[2])
    d = exograsp.Detector().detect(f.depth, f.intrinsics, labels=True)
    labels = d.labels()
    assert labels.dtype == np.uint16 and labels.shape == f.depth.shape
    np.testing.assert_array_equal(labels, from_cli)
    assert set(np.unique(labels)) >= {0, 1, 3}
    assert (labels == 3 + d.target.id).sum() > 0


def test_points_are_the_cloud_of_step_1():
    f = exograsp.load_frame(FRAMES[2])
    d = exograsp.Detector().detect(f.depth, f.intrinsics, points=True)
    p = d.points()
    assert p.dtype == np.float32 and p.shape == (d.n_points, 3)
    assert np.all(p[:, 2] > 0)
    # The target's centroid is the mean of its cluster's points: inside the cloud's extent.
    c = np.array(d.target.centroid_mm)
    assert np.all(c >= p.min(axis=0)) and np.all(c <= p.max(axis=0))


def test_labels_and_points_must_be_asked_for():
    f = exograsp.load_frame(FRAMES[0])
    d = exograsp.Detector().detect(f.depth, f.intrinsics)
    with pytest.raises(exograsp.Error, match="labels=True"):
        d.labels()
    with pytest.raises(exograsp.Error, match="points=True"):
        d.points()


def test_the_detection_objects_say_what_the_json_says():
    f = exograsp.load_frame(FRAMES[2])
    d = exograsp.Detector().detect(f.depth, f.intrinsics)
    j = d.to_dict()
    assert d.status == j["status"] and d.reason == j["reason"]
    assert d.n_points == j["points"] and d.control_state == j["control_state"]
    assert d.point_weight == j["point_weight"] > 0
    assert d.plane.normal == tuple(j["plane"]["normal"]) and d.plane.d_mm == j["plane"]["d_mm"]
    assert d.plane.inliers == j["plane"]["inliers"]
    assert len(d.clusters) == len(j["clusters"]) > 1
    for c, cj in zip(d.clusters, j["clusters"]):
        assert c.id == cj["id"] and c.points == cj["points"]
        assert c.centroid_mm == tuple(cj["centroid_mm"])
        assert c.axes == [tuple(a) for a in cj["axes"]]
        assert c.eigenvalues_mm2 == tuple(cj["eigenvalues_mm2"])
        assert c.extent_mm == tuple(cj["extent_mm"]) and c.bbox_px == tuple(cj["bbox_px"])
    assert [(e.a, e.b, e.distance_mm) for e in d.edges] == [
        (e["a"], e["b"], e["distance_mm"]) for e in j["edges"]
    ]
    assert d.target.id == j["target"]["id"] and d.target.z_mm == j["target"]["z_mm"]
    assert d.timing_ms["total"] >= d.timing_ms["density"] >= 0


def test_an_empty_frame_is_invalid_not_an_error():
    intr = exograsp.Intrinsics(fx=600, fy=600, cx=319.5, cy=239.5, width=640, height=480)
    d = exograsp.Detector().detect(np.zeros((480, 640), np.uint16), intr)
    assert d.status == "invalid_frame" and d.reason
    assert d.plane is None and d.target is None and d.clusters == []


def test_read_only_and_memory_mapped_arrays_are_read_in_place(tmp_path):
    f = exograsp.load_frame(FRAMES[1])
    ro = np.array(f.depth)
    ro.flags.writeable = False
    np.save(tmp_path / "d.npy", f.depth)
    mm = np.load(tmp_path / "d.npy", mmap_mode="r")
    det = exograsp.Detector()
    a = det.detect(ro, f.intrinsics).to_dict()
    b = det.detect(mm, f.intrinsics).to_dict()
    assert without_timing(a) == without_timing(b)
    np.testing.assert_array_equal(ro, f.depth)  # the input is not modified


def test_invalid_values_of_the_intrinsics_are_masked_without_touching_the_array():
    f = exograsp.load_frame(FRAMES[5])
    depth = np.array(f.depth)
    marked = depth.copy()
    marked[:100, :] = 65535  # a sensor's "no depth" code
    with_invalid = exograsp.Intrinsics.from_dict(dict(f.intrinsics.to_dict(), invalid=[65535]))
    det = exograsp.Detector()
    cleared = depth.copy()
    cleared[:100, :] = 0
    a = det.detect(marked, with_invalid).to_dict()
    b = det.detect(cleared, f.intrinsics).to_dict()
    assert without_timing(a) == without_timing(b)
    assert (marked[:100, :] == 65535).all()


def test_depth_unit_overrides_the_intrinsics_as_the_cli_flag_does(cli):
    line = cli("detect", "--depth-unit", "0.0008", FRAMES[6])[0]
    f = exograsp.load_frame(FRAMES[6])
    det = exograsp.Detector()
    d = det.detect(f.depth, f.intrinsics, depth_unit=0.0008, frame=line["frame"])
    assert without_timing(d.to_dict()) == without_timing(line)
    assert d.to_dict() != det.detect(f.depth, f.intrinsics, frame=line["frame"]).to_dict()


def test_threads_with_a_detector_each_give_the_serial_results():
    frames = [exograsp.load_frame(p) for p in FRAMES]
    serial = [without_timing(exograsp.Detector().detect(f.depth, f.intrinsics).to_dict()) for f in frames]
    results = [[None] * len(frames) for _ in range(3)]

    def work(t):
        det = exograsp.Detector()
        for i, f in enumerate(frames):
            results[t][i] = without_timing(det.detect(f.depth, f.intrinsics).to_dict())

    threads = [threading.Thread(target=work, args=(t,)) for t in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [serial] * 3


def test_config_keywords_dicts_and_presets():
    assert exograsp.Detector(prosac_tau_mm=8).config["prosac"]["tau_mm"] == 8
    assert exograsp.Detector({"prosac.tau_mm": 8}).config == exograsp.Detector(prosac_tau_mm=8).config
    assert exograsp.Detector(min_valid_points=500).config["min_valid_points"] == 500
    assert exograsp.Detector(target_rule="optical_axis").config["target"]["rule"] == "optical_axis"
    assert exograsp.Detector(preset="exact").config["cloud"]["decimation"] == 1
    assert exograsp.Detector(preset="exact", cloud_decimation=2).config["cloud"]["decimation"] == 2
    assert dict(exograsp.presets())["exact"] == ["cloud.decimation=1"]
    # The CLI's presets: `paper` is Algorithm 1 as written.
    assert exograsp.Detector(preset="paper").config["cloud"]["range_adaptive"] is False
    assert [n for n, _ in exograsp.presets()] == ["default", "paper", "exact"]
    toml = exograsp.Detector(prosac_tau_mm=8).config_toml()
    assert "tau_mm = 8" in toml


# ---- bad inputs: each a clear exception -------------------------------------------------------


@pytest.fixture(scope="module")
def frame():
    return exograsp.load_frame(FRAMES[0])


@pytest.mark.parametrize("dtype", [np.int32, np.int16, np.uint8, np.float16, np.bool_, np.uint32])
def test_a_wrong_dtype_is_refused(frame, dtype):
    with pytest.raises(exograsp.InvalidInputError, match=r"expected dtype uint16 .* got"):
        exograsp.Detector().detect(frame.depth.astype(dtype), frame.intrinsics)


def test_a_big_endian_array_is_refused(frame):
    with pytest.raises(ValueError, match=">u2"):
        exograsp.Detector().detect(frame.depth.astype(">u2"), frame.intrinsics)


@pytest.mark.parametrize("shape", [(480, 640, 1), (1, 480, 640), (480 * 640,), ()])
def test_an_array_that_is_not_2d_is_refused(frame, shape):
    with pytest.raises(ValueError, match=r"expected a 2-D array \(height, width\), got a \d-D array"):
        exograsp.Detector().detect(frame.depth.reshape(shape) if shape else np.zeros((), np.uint16), frame.intrinsics)


@pytest.mark.parametrize("view", ["every_other_column", "transposed", "fortran"])
def test_a_non_contiguous_array_is_refused(frame, view):
    depth = {
        "every_other_column": frame.depth[:, ::2],
        "transposed": frame.depth.T,
        "fortran": np.asfortranarray(frame.depth),
    }[view]
    with pytest.raises(ValueError, match="C-contiguous.*numpy.ascontiguousarray"):
        exograsp.Detector().detect(depth, frame.intrinsics)


def test_intrinsics_of_another_size_are_refused(frame):
    with pytest.raises(ValueError, match="intrinsics are for a 640x480 image but the depth image is 320x240"):
        exograsp.Detector().detect(frame.depth[::2, ::2].copy(), frame.intrinsics)


def test_not_an_array_is_refused(frame):
    with pytest.raises(ValueError, match="expected a 2-D numpy.ndarray.*got list"):
        exograsp.Detector().detect(frame.depth.tolist(), frame.intrinsics)
    with pytest.raises(ValueError, match="intrinsics: expected an exograsp.Intrinsics or a dict, got str"):
        exograsp.Detector().detect(frame.depth, "intrinsics.json")


@pytest.mark.parametrize("unit", [0.0, -0.001, float("nan"), float("inf")])
def test_a_bad_depth_unit_is_refused(frame, unit):
    with pytest.raises(ValueError, match="depth_unit: expected metres per depth unit"):
        exograsp.Detector().detect(frame.depth, frame.intrinsics, depth_unit=unit)


def test_float_depth_too_far_for_16_bits_is_refused(frame):
    metres = np.full((480, 640), 70.0, np.float32)
    with pytest.raises(ValueError, match="float depth up to 70 m does not fit"):
        exograsp.Detector().detect(metres, frame.intrinsics)


def test_bad_parameters_name_the_key(tmp_path):
    with pytest.raises(exograsp.InvalidInputError, match=r"prosac.tau_mm=-1: invalid parameter `prosac.tau_mm`"):
        exograsp.Detector(prosac_tau_mm=-1)
    with pytest.raises(ValueError, match="bogus"):
        exograsp.Detector(prosac_bogus=1)
    with pytest.raises(ValueError, match="unknown preset `fast`"):
        exograsp.Detector(preset="fast")
    with pytest.raises(ValueError, match="parameter `prosac.tau_mm`: expected a bool, int, float, str or list, got set"):
        exograsp.Detector({"prosac.tau_mm": {8}})
    with pytest.raises(exograsp.NotFoundError, match="missing.toml: cannot read the detector configuration"):
        exograsp.Detector(config=tmp_path / "missing.toml")
    with pytest.raises(FileNotFoundError):
        exograsp.Detector(config=tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[prosac\n")
    with pytest.raises(ValueError, match="bad.toml"):
        exograsp.Detector(config=bad)
    with pytest.raises(ValueError, match="config: expected a TOML file path or a dict, got int"):
        exograsp.Detector(config=3)


def test_every_error_is_an_exograsp_error():
    assert issubclass(exograsp.InvalidInputError, exograsp.Error)
    assert issubclass(exograsp.InvalidInputError, ValueError)
    assert issubclass(exograsp.NotFoundError, exograsp.Error)
    assert issubclass(exograsp.NotFoundError, FileNotFoundError)
