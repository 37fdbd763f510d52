"""exograsp.open: every --source spec as an iterator, equal to `exograsp detect --source`."""

import pytest

import exograsp
from conftest import BAG, UOIS, without_timing


@pytest.mark.parametrize("spec", [f"bag:{BAG}", f"bag:{BAG.with_suffix('.db3')}", f"dir:{UOIS}"])
def test_a_source_gives_the_cli_json_frame_by_frame(cli, spec):
    lines = cli("detect", "--source", spec)
    det = exograsp.Detector()
    with exograsp.open(spec) as src:
        got = [det.detect(f.depth, f.intrinsics, frame=f.origin).to_dict() for f in src]
    assert len(got) == len(lines) == 9
    assert [without_timing(g) for g in got] == [without_timing(line) for line in lines]


def test_frames_carry_their_clock_and_number():
    with exograsp.open(f"bag:{BAG}") as src:
        frames = list(src)
    assert [f.frame_number for f in frames] == list(range(1, 10))
    ts = [f.timestamp_s for f in frames]
    assert ts == sorted(ts) and ts[1] - ts[0] == pytest.approx(0.1)
    assert frames[0].depth.shape == (480, 640) and frames[0].depth.dtype.name == "uint16"
    assert frames[0].intrinsics.depth_unit_m == frames[0].depth_unit_m == 0.001


def test_the_simulator_is_a_source():
    with exograsp.open("sim:approach:banana?frames=3&size=160x120&seed=7") as src:
        frames = list(src)
    assert len(frames) == 3 and frames[0].depth.shape == (120, 160)


def test_a_closed_source_ends():
    src = exograsp.open(f"bag:{BAG}")
    next(src)
    src.close()
    assert src.closed
    assert list(src) == []


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(exograsp.NotFoundError, match="nope.bag"):
        exograsp.open(f"bag:{tmp_path / 'nope.bag'}")
    with pytest.raises(FileNotFoundError):
        exograsp.open(f"dir:{tmp_path / 'nope'}")


def test_a_bad_spec_names_the_grammar():
    with pytest.raises(exograsp.InvalidInputError, match="sim:approach"):
        exograsp.open("sim:nothing")
