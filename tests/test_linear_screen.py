"""The campaign's linear screen closes a Kalman-filter LQR (+ piezo damping) exactly as the
controller object does (issue 14 with the unsteady wing): on the design model itself the
batched matrices reproduce the modal simulator running the controller, step for step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from avc_mj.data import scenarios_dir
from avc_mj.modal.aero import aeroelastic_state_space
from avc_mj.modal.linear_campaign import (
    aeroelastic_root_state_space,
    batch_envelope,
    design_projection,
    linear_condition,
    sensor_residual,
)
from avc_mj.modal.model import ModalModel
from avc_mj.runs.campaign import _screen_law
from avc_mj.runs.case import Case, run_case
from avc_mj.runs.control_setup import make_controller
from avc_mj.runs.scenario import build_gust, load_scenario

DURATION_S = 3.0


def test_screen_kalman_loop_equals_the_controller_object():
    sc = load_scenario(scenarios_dir() / "uav_gust_1cos.toml")
    sc = dataclasses.replace(sc, duration_s=DURATION_S)
    var = next(v for v in sc.variants if v.name == "lqr+piezo_damping")
    assert var.controller.lqr.estimator == "kalman"
    wing = sc.wing_for(var)
    design = ModalModel(wing, sc.design_bending_modes, sc.design_torsion_modes)
    plant = aeroelastic_state_space(design, wing.aero, sc.spanwise)
    ctrl = make_controller(var.controller, design, plant, file="t", field="v")
    screen = aeroelastic_root_state_space(design, wing.aero, sc.spanwise)
    P = design_projection(design, design.nb, design.nt)
    Z = np.zeros_like(P)
    F, est = _screen_law(ctrl, plant, np.block([[P, Z], [Z, P]]), screen)
    assert est is not None and F is not None  # Kalman LQR + static piezo damping
    dt = var.controller.period_s
    cond = linear_condition(
        screen, dt, feedback=F, v_max_v=design.v_max_v, control_period_s=dt, estimator=est
    )
    t = np.arange(int(round(DURATION_S / dt)) + 1) * dt
    gust = np.asarray(build_gust(sc, 0).velocity_m_s(t))[:, None]
    env = batch_envelope([cond], [gust])[0]
    rec = run_case(Case(sc, var.name, 0, model="modal")).record
    for name in ("tip_w_m", "tip_theta_rad", "root_bending_nm", "root_torque_nm", "voltage_v"):
        y = np.asarray(rec.signal(name))
        scale = np.max(np.abs(y))
        print(name, env[f"{name}_max"][0], y.max(), env[f"{name}_min"][0], y.min())
        assert env[f"{name}_max"][0] == pytest.approx(y.max(), abs=1e-9 * scale)
        assert env[f"{name}_min"][0] == pytest.approx(y.min(), abs=1e-9 * scale)


def test_sensor_residual_is_the_left_out_compliance():
    """Collocated static V -> s: truncated + residual = 24 + 24 modes exactly, and the
    residual is not small at 4 + 4 (the slow convergence it corrects)."""
    sc = load_scenario(scenarios_dir() / "uav_gust_1cos.toml")
    wing = sc.wing_for(sc.variants[0])
    m4 = ModalModel(wing, 4, 4)
    r = sensor_residual(m4)
    full = m4.sensor_rows @ np.linalg.solve(m4.K, m4.Eu) + r
    fine = ModalModel(wing, 24, 24)
    assert np.allclose(full, fine.sensor_rows @ np.linalg.solve(fine.K, fine.Eu), rtol=1e-10)
    assert r[0, 0] > 0.5 * full[0, 0]
