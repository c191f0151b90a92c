"""Scenario runs with the unsteady theory: the MuJoCo wing carries its lag states, starts
them at their steady values at trim, and flies the thesis wing at 25 m/s (below its
unsteady flutter speed, 35.2 m/s; docs/stability.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import run_scenario

WING = Path(__file__).resolve().parent.parent / "scenarios" / "wings" / "thesis_uav_wing.toml"


def _scenario(tmp_path: Path, gust: bool, incidence_deg: float) -> Path:
    text = f"""name = "unsteady_run"
wing = "{WING}"
duration_s = 1.0
[wing_overrides.aero]
theory = "unsteady"
speed_m_s = 25.0
root_incidence_deg = {incidence_deg}
[model]
segments = 8
[flight]
aero = true
"""
    if gust:
        text += '[gust]\ntype = "one_minus_cosine"\ngradient_m = 6.0\ndesign_velocity_m_s = 0.5\n'
    text += '[[variants]]\nname = "open_loop"\n'
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def test_a_run_from_trim_starts_without_a_wagner_transient(tmp_path) -> None:
    """1° root incidence, no gust, started at the static trim with the lag states at
    Q/β: the tip stays at its trim deflection (to 1e-6 of it) — with the lag states at zero
    the circulation would build up from half its value (Wagner) and the wing would move."""
    res = run_scenario(load_scenario(_scenario(tmp_path, False, 1.0)), tmp_path / "o")
    rec = res.records[0]
    w = rec.signal("tip_w_m")
    assert rec.status == "completed" and abs(w[0]) > 1e-3
    assert np.max(np.abs(w - w[0])) < 1e-6 * abs(w[0])


def test_the_thesis_wing_flies_a_gust_at_25_m_s_with_lag_states(tmp_path) -> None:
    res = run_scenario(load_scenario(_scenario(tmp_path, True, 0.0)), tmp_path / "o")
    s = json.loads((res.out_dir / "summary.json").read_text())["variants"]["open_loop"]
    assert s["status"] == "completed" and not s["warnings"]
    lam = s["linear_eigenvalues"]["open_loop"]
    assert max(e["real"] for e in lam) < 0.0  # the unsteady design model is stable at 25 m/s
    assert len(lam) > 16  # q, qdot and the lag states of the 2 + 2-mode design model
    assert s["tip_w_m"]["peak"] > 0.0
