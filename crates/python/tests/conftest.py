"""Shared fixtures: the repository's bundled frames and the `exograsp` CLI to compare with."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
UOIS = REPO / "fixtures" / "uois_lab_tabletop"
BAG = REPO / "fixtures" / "recordings" / "uois_lab_tabletop_9frames.bag"


def _find_cli():
    env = os.environ.get("EXOGRASP_BIN")
    if env:
        return pathlib.Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "exograsp"
        if p.exists():
            return p
    return None


@pytest.fixture(scope="session")
def cli():
    """Runs `exograsp ARGS...` and returns its JSON lines as dicts."""
    exe = _find_cli()
    if exe is None or not exe.exists():
        pytest.fail(
            "the exograsp CLI is needed to compare with: build it (cargo build -p exograsp) "
            "or set EXOGRASP_BIN"
        )

    def run(*args, check=True, raw=False):
        out = subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, check=False
        )
        if check and out.returncode != 0:
            raise AssertionError(f"exograsp {' '.join(map(str, args))}: {out.stderr}")
        if raw:
            return out.stdout
        return [json.loads(line) for line in out.stdout.splitlines() if line.strip()]

    return run


def without_timing(d):
    """A detection's JSON object without its wall times (the only part that varies)."""
    d = dict(d)
    timing = d.pop("timing_ms", None)
    if timing is not None:
        assert set(timing) == {"cloud", "density", "prosac", "residual", "dbscan", "scene", "total"}
    return d
