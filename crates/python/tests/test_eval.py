"""exograsp.eval.accuracy: the report of `exograsp eval accuracy --format json`."""

import json

import pytest

import exograsp


def _without_timing(report):
    report = json.loads(json.dumps(report))
    for run in report["runs"]:
        for s in run["sets"]:
            timing = s["report"].pop("timing")
            assert "median_ms" in timing
            for f in s["report"]["frames"]:
                assert f.pop("total_ms") >= 0  # wall time, the one part that varies
    return report


@pytest.fixture(scope="module")
def labelled(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("scenes")
    cli("sim", "scenes", "--count", "4", "--seed", "11", "--width", "320", "--height", "240",
        "--out", out)
    return out


def test_accuracy_is_the_cli_report(cli, labelled):
    from_cli = json.loads(cli("eval", "accuracy", "--format", "json", labelled, raw=True))
    report = exograsp.eval.accuracy(labelled)
    assert _without_timing(report) == _without_timing(from_cli)
    assert report["runs"][0]["sets"][0]["report"]["summary"]["frames"] == 4


def test_overrides_are_the_cli_set(cli, labelled):
    from_cli = json.loads(cli("eval", "accuracy", "--format", "json", "--set", "prosac.tau_mm=8",
                              "--iou", "0.4", labelled, raw=True))
    report = exograsp.eval.accuracy([labelled], prosac_tau_mm=8, iou=0.4)
    assert _without_timing(report) == _without_timing(from_cli)
    assert report["runs"][0]["settings"] == "prosac.tau_mm=8"


def test_bad_evaluation_arguments(tmp_path):
    with pytest.raises(exograsp.NotFoundError):
        exograsp.eval.accuracy(tmp_path / "missing")
    with pytest.raises(ValueError, match="labels"):
        exograsp.eval.accuracy(tmp_path, labels="coco")
    with pytest.raises(ValueError, match="iou"):
        exograsp.eval.accuracy(tmp_path, iou=1.5)
    with pytest.raises(ValueError, match="dirs"):
        exograsp.eval.accuracy([])
