"""Runs that would report success on a wrong result now stop (issue 16, items 1 and 2)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from avc_mj.core.errors import ConfigError
from avc_mj.core.watch import LeftRange, ResponseWatch, WatchLimits
from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import run_scenario

WING = Path(__file__).resolve().parent.parent / "scenarios" / "wings" / "thesis_uav_wing.toml"


def _scenario(tmp_path: Path, speed: float, duration: float, excitation: str) -> Path:
    text = f"""name = "watch"
wing = "{WING}"
duration_s = {duration}
[model]
segments = 8
[flight]
aero = true
speed_m_s = {speed}
[wing_overrides.aero]
theory = "quasi_steady"        # these cases sit around the quasi-steady flutter (14.4 m/s)
{excitation}
[[variants]]
name = "open_loop"
"""
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


GUST = '[gust]\ntype = "one_minus_cosine"\ngradient_m = 6.0\ndesign_velocity_m_s = 1.0'


def _run(tmp_path, path):
    notes: list[str] = []
    res = run_scenario(
        load_scenario(path), tmp_path / "o", rerun=False, progress=False, notify=notes.append
    )
    v = json.loads((res.out_dir / "summary.json").read_text())["variants"]["open_loop"]
    return res, v, notes


def test_far_above_flutter_the_run_leaves_the_small_angle_range(tmp_path) -> None:
    """60 m/s (the linear model: max Re λ = +12.85 1/s): stopped when the tip twist passes
    20°, at a fraction of a second, no longer 'completed' with a 12.5 m tip deflection."""
    res, v, notes = _run(tmp_path, _scenario(tmp_path, 60.0, 3.0, GUST))
    assert v["status"] == "diverged" and "small-angle range" in v["status_detail"]
    assert any("unstable" in n and "+12.8" in n for n in notes)
    assert v["warnings"] and res.exit_code == 1
    assert res.records[0].t_s[-1] < 1.0


def test_slow_flutter_growth_is_caught(tmp_path) -> None:
    """20 m/s (max Re λ = +0.55 1/s): the twist grows slowly; the growth test stops the run
    once the peak has grown in 4 consecutive windows (x2), well before 1 rad."""
    res, v, notes = _run(tmp_path, _scenario(tmp_path, 20.0, 8.0, GUST))
    assert v["status"] == "diverged" and "grew" in v["status_detail"]
    assert res.records[0].t_s[-1] < 6.0
    assert abs(res.records[0].signal("tip_theta_rad")).max() < 0.1


def test_below_flutter_the_run_completes(tmp_path) -> None:
    res, v, notes = _run(tmp_path, _scenario(tmp_path, 12.0, 6.0, GUST))
    assert v["status"] == "completed" and not notes and not v["warnings"]


def test_a_gust_shorter_than_the_step_is_refused(tmp_path) -> None:
    short = GUST.replace("gradient_m = 6.0", "gradient_m = 0.05")
    with pytest.raises(ConfigError, match="gust.gradient_m.*10 time steps"):
        run_scenario(load_scenario(_scenario(tmp_path, 12.0, 1.0, short)), tmp_path / "o")


def test_a_mujoco_warning_ends_the_run(tmp_path) -> None:
    """A 1e11 N tip load: MuJoCo flags the control as bad and would zero it silently."""
    load = "[load]\nforce_n = 1.0e11\nhold_s = 0.1"
    text = _scenario(tmp_path, 12.0, 0.5, "").read_text().replace("aero = true", "aero = false")
    p = tmp_path / "load.toml"
    p.write_text(text.replace("[[variants]]", load + "\n[[variants]]"))
    res, v, _ = _run(tmp_path, p)
    assert v["status"] == "diverged"
    assert "MuJoCo mjWARN" in v["status_detail"]


def test_watch_growth_rule() -> None:
    w = ResponseWatch(WatchLimits(growth_window_s=1.0, growth_floor={"x": 0.1}))
    peaks = [1.0, 1.1, 1.3, 1.6, 2.1, 2.5]  # 5 rises, x2.5 after the first 4
    with pytest.raises(LeftRange, match="grew in 4 consecutive"):
        for k, p in enumerate(peaks):
            w.update(float(k), {"x": p})
            w.update(k + 0.5, {"x": -p})
    w = ResponseWatch(WatchLimits(growth_window_s=1.0, growth_floor={"x": 0.1}))
    for k, p in enumerate([1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6]):  # rising, but x1.45 over 4
        w.update(float(k), {"x": p})


def test_spectral_step_is_stable_accurate_and_divides_the_periods(tmp_path) -> None:
    """The spectral rule on the UAV wing at 32 segments: the map with the air stays stable to
    ~2 ms (10x the chain rule's 0.2 ms); with 5 ms control and 2 ms sample periods the step
    is 1 ms (dividing both); a run with the rule (no periods to divide: 0.8 of the limit)
    peaks within 0.2 % of a 0.2 ms run."""
    import mujoco

    from avc_mj.config.wing import load_wing
    from avc_mj.mj.aero_callback import AeroCallback
    from avc_mj.mj.build import build_wing
    from avc_mj.mj.callbacks import installed
    from avc_mj.mj.integrator import spectral_radius, spectral_timestep

    wing = load_wing(WING)
    aero = dataclasses.replace(wing.aero, theory="quasi_steady", speed_m_s=12.0)
    wm = build_wing(wing, 32)
    d = mujoco.MjData(wm.model)
    mujoco.mj_forward(wm.model, d)
    with installed(AeroCallback(wm, aero)):
        dt, limit = spectral_timestep(
            wm.model, d, periods_s=(0.005, 0.002), omega_retained_rad_s=99.6
        )
        assert spectral_radius(wm.model, d, dt) <= 1.0 + 1e-9
        assert spectral_radius(wm.model, d, 1.05 * limit) > 1.0
    assert dt == pytest.approx(1e-3, rel=1e-12) and limit > 4 * wm.model.opt.timestep
    peaks = {}
    for tag, extra in (("ref", "timestep_s = 0.0002"), ("spectral", 'step_rule = "spectral"')):
        text = _scenario(tmp_path, 12.0, 2.0, GUST).read_text()
        text = text.replace("segments = 8", f"segments = 32\n{extra}")
        p = tmp_path / f"{tag}.toml"
        p.write_text(text)
        res = run_scenario(load_scenario(p), tmp_path / tag, rerun=False, progress=False)
        rec = res.records[0]
        peaks[tag] = [abs(rec.signal(k)).max() for k in ("tip_w_m", "tip_theta_rad")]
        step = rec.meta["timestep_s"]
        assert step == pytest.approx(2e-4) if tag == "ref" else 5e-4 < step <= 0.8 * limit
    np.testing.assert_allclose(peaks["spectral"], peaks["ref"], rtol=2e-3)
