"""examples/python/sweep.py runs (at tiny settings) and plots one line per level."""

import subprocess
import sys

from conftest import ROOT, SCENES


def test_the_sweep_example_plots_time_against_error(tmp_path):
    out = tmp_path / "sweep.svg"
    run = subprocess.run(
        [sys.executable, ROOT / "examples" / "python" / "sweep.py", SCENES / "invisible.toml",
         "--size", "16x12", "--levels", "0,3", "--spp", "1,2", "--reference-spp", "8",
         "--out", out],
        capture_output=True, text=True, check=True,
    )
    lines = run.stdout.splitlines()
    assert len(lines) == 5 and lines[-1] == f"wrote {out}"
    assert lines[0].startswith("-O0     1 spp")
    text = out.read_text()
    assert text.startswith("<svg") and text.count('class="level"') == 2
