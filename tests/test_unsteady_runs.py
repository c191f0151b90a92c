"""Scenario runs with the unsteady theory: the MuJoCo wing carries its lag states, starts
them at their steady values at trim, and flies the thesis wing at 25 m/s (below its
unsteady flutter speed, 35.2 m/s; docs/stability.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import run_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
WING = SCENARIOS / "wings" / "thesis_uav_wing.toml"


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


def test_sampled_loop_map_is_the_controllers_own_loop() -> None:
    """The Kalman-filter loop of ``uav_gust_1cos``'s LQR + piezo damping, stepped with the
    controller object itself on the ZOH design plant, follows Φᵏ z₀ of
    ``sampled_loop_matrix`` to round-off (small state: no clipping), and its eigenvalues
    all lie inside the unit circle."""
    from avc_mj.controllers.base import parse_modal_plant
    from avc_mj.controllers.closed_loop import sampled_loop_eigenvalues, sampled_loop_matrix
    from avc_mj.modal.aero import aeroelastic_state_space
    from avc_mj.modal.model import ModalModel
    from avc_mj.runs.control_setup import make_controller

    sc = load_scenario(SCENARIOS / "uav_gust_1cos.toml")
    var = next(v for v in sc.variants if v.controller.kind == "lqr+piezo_damping")
    wing = sc.wing_for(var)
    design = ModalModel(wing, sc.design_bending_modes, sc.design_torsion_modes)
    plant = aeroelastic_state_space(design, wing.aero, sc.spanwise)
    ctrl = make_controller(var.controller, design, plant)
    phi = sampled_loop_matrix(plant, ctrl)
    kf = next(m for m in ctrl.members if getattr(m, "kalman", None) is not None).kalman
    parts = parse_modal_plant(plant)
    n = parts.n_states
    x = 1e-4 * np.random.default_rng(0).standard_normal(n)
    z = np.concatenate([x, np.zeros(n)])  # the filter starts from a zero estimate
    u = np.zeros(parts.n_patches)
    ctrl.reset()
    err, clipped = 0.0, False
    for k in range(400):
        y = kf.C @ x + kf.D @ u
        meas = {"sensor": y, "q": x[parts.q_rows], "qdot": x[parts.qdot_rows]}
        u = ctrl(k * ctrl.period_s, meas)
        clipped = clipped or ctrl.last_clip.any
        x = kf.A_d @ x + kf.B_d @ u
        z = phi @ z
        err = max(err, float(np.max(np.abs(x - z[:n]))) / float(np.max(np.abs(z[:n]))))
    assert not clipped
    assert err < 1e-9
    lam = sampled_loop_eigenvalues(plant, ctrl)
    assert np.max(lam.real) < 0.0
