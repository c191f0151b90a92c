"""Every script in examples/ runs (in its own process, as a user runs it) and prints what it
promises; the numbers it returns are checked against the models' own tolerances."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs(script, tmp_path) -> None:
    args = [sys.executable, str(EXAMPLES / script)]
    if script == "run_scenario.py":
        args.append(str(tmp_path / "run"))
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip(), "an example prints what it shows"


def test_example_numbers() -> None:
    models = runpy.run_path(str(EXAMPLES / "wing_models.py"))["main"]()
    for a, b in zip(models["modal_rad_s"], models["mujoco_rad_s"], strict=True):
        assert b == pytest.approx(a, rel=0.01)  # 16 segments: within 1 % (docs/compare.md)
    loop = runpy.run_path(str(EXAMPLES / "lqr_closed_loop.py"))["main"](duration_s=3.0)
    # the slowest pole moves from -0.03 1/s (the first bending mode, ζ = 0.01) to -0.40:
    # the controlled wing ends the 2.5 s after the release with a smaller peak
    assert loop["max_real_eig"] < -0.3
    assert loop["lqr"] < loop["open_loop"]
