"""poxel.bench: the rows of runs.json, against a rendered reference or an image file."""

import json

import numpy as np
import pytest

import poxel
from conftest import SCENES, read_exr

INVISIBLE = SCENES / "invisible.toml"
KEYS = {"level", "strategy", "spp", "seconds", "shade_seconds", "compile_seconds",
        "instructions", "error_budget", "rmse", "rel_mse", "max_abs", "psnr", "pareto"}


def test_bench_rows_against_a_rendered_reference(tmp_path):
    rows = poxel.bench(INVISIBLE, levels=(0, 3), spp=(1, 2), size=(16, 12), reference_spp=4,
                       out=tmp_path)
    assert [(r["level"], r["spp"]) for r in rows] == [(0, 1), (0, 2), (3, 1), (3, 2)]
    for r in rows:
        assert set(r) == KEYS
        assert r["strategy"] == "default"
        assert r["seconds"] > 0 and r["rmse"] > 0
    assert rows[0]["error_budget"] is None and rows[2]["error_budget"] == pytest.approx(1e-5)
    assert any(r["pareto"] for r in rows)
    written = json.loads((tmp_path / "runs.json").read_text())
    assert written["runs"] == rows
    assert written["reference"] == {"level": 0, "spp": 4}
    assert written["run"] == poxel.run_info()
    assert (tmp_path / "runs.csv").exists() and (tmp_path / "time_error.svg").exists()


def test_bench_against_a_reference_image(tmp_path, cli):
    reference = tmp_path / "reference.exr"
    cli("render", INVISIBLE, "--size", "16x12", "--spp", "2", "-o", reference)
    assert read_exr(reference).shape == (12, 16, 3)
    rows = poxel.bench(INVISIBLE, levels=(0, 2), spp=(1, 2), size=(16, 12), reference=reference)
    by = {(r["level"], r["spp"]): r for r in rows}
    # The reference is the image these runs render at 2 spp: no error at all.
    assert by[(0, 2)]["rmse"] == 0.0 and by[(2, 2)]["rmse"] == 0.0
    assert by[(0, 1)]["rmse"] > 0.0


def test_a_reference_of_another_size_raises(tmp_path, cli):
    reference = tmp_path / "small.exr"
    cli("render", INVISIBLE, "--size", "8x6", "--spp", "1", "-o", reference)
    with pytest.raises(poxel.BenchError, match="the reference is 8x6 but the benchmark renders 16x12"):
        poxel.bench(INVISIBLE, levels=(2,), spp=(1,), size=(16, 12), reference=reference)
    with pytest.raises(ValueError, match="reference_spp"):
        poxel.bench(INVISIBLE, reference=reference, reference_spp=16)


def test_bench_errors_are_exceptions(tmp_path):
    with pytest.raises(poxel.BenchError, match="level"):
        poxel.bench(INVISIBLE, levels=(9,), spp=(1,), size=(8, 8), reference_spp=1)
    with pytest.raises(poxel.BenchError, match="--spp 0"):
        poxel.bench(INVISIBLE, levels=(0,), spp=(0,), size=(8, 8), reference_spp=1)
    with pytest.raises(poxel.BenchError, match="strategy"):
        poxel.bench(INVISIBLE, levels=(0,), spp=(1,), strategies=("fastest",), size=(8, 8))
    with pytest.raises(poxel.BenchError, match="does not exist"):
        poxel.bench(tmp_path / "none.toml", levels=(0,), spp=(1,))


def test_bench_takes_a_scene_dict():
    import tomllib

    scene = tomllib.loads(INVISIBLE.read_text())
    rows = poxel.bench(scene, levels=(2,), spp=(1,), size=(8, 8), reference_spp=2)
    assert len(rows) == 1 and np.isfinite(rows[0]["rmse"])
