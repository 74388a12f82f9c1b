"""poxel.render: the command line's pixels, bit for bit; scenes as paths, text and dicts;
errors as exceptions; the statistics with the run's metadata; the GIL released."""

import json
import os
import signal
import threading
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import poxel
from conftest import SCENES, bits, read_exr

CORNELL = SCENES / "cornell_box.toml"
INVISIBLE = SCENES / "invisible.toml"


@pytest.mark.parametrize(
    "options, flags",
    [
        ({}, []),
        (
            {"level": 0, "sampler": "independent", "seed": 7, "threads": 1},
            ["-O0", "--sampler", "independent", "--seed", "7", "--threads", "1"],
        ),
        ({"level": 3, "error_budget": 1e-3}, ["-O3", "--error-budget", "1e-3"]),
    ],
)
def test_a_render_is_the_command_lines_exr_bit_for_bit(tmp_path, cli, options, flags):
    out = tmp_path / "cornell.exr"
    cli("render", CORNELL, "--size", "40x30", "--spp", "3", *flags, "-o", out)
    expected = read_exr(out)
    result = poxel.render(CORNELL, size=(40, 30), spp=3, **options)
    assert result.image.shape == (30, 40, 3)
    assert result.image.dtype == np.float32
    assert result.image.flags["C_CONTIGUOUS"]
    assert np.array_equal(bits(result.image), bits(expected))
    # Not a black frame that would match anything.
    assert result.image.mean() > 0.01


def test_levels_0_and_2_give_the_same_bits():
    a = poxel.render(INVISIBLE, size=(32, 20), spp=2, level=0).image
    b = poxel.render(INVISIBLE, size=(32, 20), spp=2, level="O2").image
    assert np.array_equal(bits(a), bits(b))


def test_another_seed_gives_another_image():
    a = poxel.render(INVISIBLE, size=(32, 20), spp=2, seed=1).image
    b = poxel.render(INVISIBLE, size=(32, 20), spp=2, seed=2).image
    assert not np.array_equal(bits(a), bits(b))


def test_a_scene_is_a_path_a_toml_string_or_a_dict():
    text = INVISIBLE.read_text()
    options = {"size": (24, 16), "spp": 2}
    images = [
        poxel.render(str(INVISIBLE), **options).image,
        poxel.render(INVISIBLE, **options).image,
        poxel.render(text, **options).image,
        poxel.render(tomllib.loads(text), **options).image,
    ]
    for image in images[1:]:
        assert np.array_equal(bits(image), bits(images[0]))


def test_relative_paths_of_a_scene_text_are_from_the_current_directory(monkeypatch):
    text = CORNELL.read_text()
    with pytest.raises(poxel.SceneError):
        poxel.render(text, size=(8, 8), spp=1)
    monkeypatch.chdir(SCENES)
    a = poxel.render(text, size=(16, 12), spp=1).image
    b = poxel.render(CORNELL, size=(16, 12), spp=1).image
    assert np.array_equal(bits(a), bits(b))


def test_a_scene_with_a_syntax_error_raises_scene_error_with_its_line_and_column():
    text = '[render]\nsize = [16, 16]\n\n[camera]\nfov = "wide"\n'
    with pytest.raises(poxel.SceneError) as e:
        poxel.render(text)
    assert e.value.path == "<string>"
    assert (e.value.line, e.value.column) == (5, 7)
    assert str(e.value).startswith("<string>:5:7: ")
    assert isinstance(e.value, poxel.Error)


def test_bad_scenes_raise_scene_error():
    with pytest.raises(poxel.SceneError) as e:
        poxel.render("no/such/scene.toml")
    assert "does not exist" in str(e.value)
    scene = tomllib.loads(INVISIBLE.read_text())
    scene["camera"]["fov"] = -5.0
    with pytest.raises(poxel.SceneError) as e:
        poxel.render(scene)
    assert e.value.path == "<dict>" and e.value.field.startswith("camera")
    scene = tomllib.loads(INVISIBLE.read_text())
    scene["materials"]["ghost"]["shader"] = "invisibl()"
    with pytest.raises(poxel.SceneError) as e:
        poxel.render(scene)
    assert e.value.material == "ghost"
    assert "did you mean `invisible`" in str(e.value)
    with pytest.raises(ValueError, match="not a TOML value"):
        poxel.render({"render": {"size": [16, object()]}})
    with pytest.raises(TypeError):
        poxel.render(42)


@pytest.mark.parametrize(
    "options, message",
    [
        ({"time_limit": 0.0}, "time_limit"),
        ({"time_limit": float("nan")}, "time_limit"),
        ({"aovs": ["normals"]}, "aovs"),
        ({"level": 7}, "level"),
        ({"threads": 0}, "threads"),
        ({"spp": 0}, "spp: must be at least 1"),
        ({"size": (0, 10)}, "size"),
        ({"sampler": "halton"}, "sampler"),
        ({"specialize": "some"}, "specialize"),
        ({"error_budget": 1e-3}, "error_budget: applies only to -O3"),
        ({"level": 3, "error_budget": 2.0}, "error_budget"),
        ({"level": 1, "specialize": "all"}, "specialize: --specialize all needs -O2"),
        ({"memory_limit": "12Q"}, "memory_limit"),
    ],
)
def test_bad_options_raise_value_error(options, message):
    with pytest.raises(ValueError) as e:
        poxel.render(INVISIBLE, **options)
    assert message in str(e.value)


def test_a_memory_limit_below_the_scene_raises_scene_error():
    with pytest.raises(poxel.SceneError, match="memory limit"):
        poxel.render(INVISIBLE, size=(4096, 4096), spp=1, memory_limit="1M")


def test_the_stats_have_the_run_metadata_and_the_error_budget():
    result = poxel.render(INVISIBLE, size=(16, 16), spp=1, threads=1)
    stats = result.stats
    for key in ["seconds", "rays", "shading_samples", "materials", "memory_bound", "run"]:
        assert key in stats, key
    assert stats["error_budget"] is None
    assert stats["shading_samples"] > 0
    run = stats["run"]
    assert run == poxel.run_info(1)
    assert run["threads"] == 1
    assert run["version"] == poxel.__version__
    for key in ["version", "commit", "cpu", "isa", "threads", "os", "arch"]:
        assert run[key], key
    budget = poxel.render(INVISIBLE, size=(16, 16), spp=1, level=3, error_budget=1e-3)
    assert budget.stats["error_budget"] == pytest.approx(1e-3)
    assert poxel.render(INVISIBLE, size=(8, 8), spp=1, level=3).stats["error_budget"] == (
        pytest.approx(1e-5)
    )


def test_the_stats_match_the_command_lines_keys(tmp_path, cli):
    out = tmp_path / "x.png"
    line = cli("render", INVISIBLE, "--size", "16x16", "--spp", "1", "--stats", "-o", out)
    expected = json.loads(line.stdout)
    stats = poxel.render(INVISIBLE, size=(16, 16), spp=1).stats
    assert sorted(stats) == sorted(expected)
    assert stats["rays"] == expected["rays"]
    assert stats["shading_samples"] == expected["shading_samples"]
    assert stats["materials"] == expected["materials"]
    assert stats["run"]["commit"] == expected["run"]["commit"]


def test_the_gil_is_released_while_rendering():
    ticks = []
    running = threading.Event()
    stop = threading.Event()

    def count():
        running.set()
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=count)
    thread.start()
    running.wait()
    start = time.perf_counter()
    poxel.render(CORNELL, size=(96, 96), spp=16, threads=1)
    end = time.perf_counter()
    stop.set()
    thread.join()
    assert end - start > 0.2, "the render is too short to tell"
    during = [t for t in ticks if start + 0.05 < t < end - 0.05]
    assert len(during) > 10


def test_ctrl_c_during_a_render_stops_it_and_raises_keyboard_interrupt():
    # The whole render takes seconds; a Ctrl-C after 0.1 s stops it at its next tile.
    full_start = time.perf_counter()
    poxel.render(CORNELL, size=(192, 192), spp=64, threads=1)
    full = time.perf_counter() - full_start
    timer = threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        poxel.render(CORNELL, size=(192, 192), spp=64, threads=1)
    timer.join()
    stopped = time.perf_counter() - start
    assert stopped > 0.1
    assert stopped < 0.5 * full, f"stopped after {stopped:.2f} s of a {full:.2f} s render"
    # The next render is not disturbed.
    assert poxel.render(INVISIBLE, size=(8, 8), spp=1).image.shape == (8, 8, 3)


def test_warnings_are_issued_and_returned(tmp_path):
    shader = tmp_path / "mine.pxl"
    shader.write_text("shader lambert() { C = kd; }\n")
    scene = tomllib.loads(INVISIBLE.read_text())
    scene["shaders"] = [str(shader)]
    with pytest.warns(poxel.PoxelWarning, match="shadows"):
        result = poxel.render(scene, size=(8, 8), spp=1)
    assert any("shadows" in w for w in result.warnings)
    assert result.aovs == {}


def test_a_time_limit_renders_whole_passes_with_the_bytes_of_their_samples():
    result = poxel.render(CORNELL, size=(32, 32), spp=4, time_limit=60.0, sampler="sobol")
    reached = result.stats["progressive"]
    # A minute is plenty for 4 samples of 32x32: every pass, then the same bytes as spp=4.
    assert reached["samples"] == 4 and reached["ended"] == "all_samples", reached
    full = poxel.render(CORNELL, size=(32, 32), spp=4, sampler="sobol")
    assert result.image.tobytes() == full.image.tobytes()
    # The AOVs likewise.
    aovs = ("albedo", "depth")
    result = poxel.render(CORNELL, size=(32, 32), spp=4, time_limit=60.0, aovs=aovs)
    full = poxel.render(CORNELL, size=(32, 32), spp=4, aovs=aovs)
    for name in aovs:
        assert result.aovs[name].tobytes() == full.aovs[name].tobytes(), name
    with pytest.raises(ValueError, match="not stratified"):
        poxel.render(CORNELL, size=(8, 8), spp=1, time_limit=1.0, sampler="stratified")


def test_aovs_come_beside_the_image_as_the_command_writes_them():
    result = poxel.render(CORNELL, size=(16, 12), spp=2, aovs=("albedo", "depth", "material_id"))
    assert set(result.aovs) == {"albedo", "depth", "material_id"}
    assert result.aovs["albedo"].shape == (12, 16, 3)
    assert result.aovs["depth"].shape == (12, 16)
    assert result.aovs["depth"].dtype == np.float32
    # The image is the same with or without AOVs; material ids are whole numbers (-1: a miss).
    plain = poxel.render(CORNELL, size=(16, 12), spp=2)
    assert result.image.tobytes() == plain.image.tobytes()
    ids = result.aovs["material_id"]
    assert np.all(ids == np.round(ids)) and ids.min() >= -1
