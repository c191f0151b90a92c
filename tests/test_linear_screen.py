"""The campaign's linear screen closes a Kalman-filter LQR (+ piezo damping) exactly as the
controller object does (issue 14 with the unsteady wing): on the design model itself the
batched matrices reproduce the modal simulator running the controller, step for step."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from avc_mj.data import scenarios_dir
from avc_mj.modal.aero import aeroelastic_state_space
from avc_mj.modal.linear_campaign import (
    aeroelastic_root_state_space,
    batch_envelope,
    design_projection,
    linear_condition,
    output_residual,
)
from avc_mj.modal.model import ModalModel
from avc_mj.runs.campaign import REDUCTION_RTOL, _screen_law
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
    r = output_residual(m4)[4:]  # the sensor rows
    full = m4.sensor_rows @ np.linalg.solve(m4.K, m4.Eu) + r
    fine = ModalModel(wing, 24, 24)
    assert np.allclose(full, fine.sensor_rows @ np.linalg.solve(fine.K, fine.Eu), rtol=1e-10)
    assert r[0, 0] > 0.5 * full[0, 0]


# ---- sampling between control instants, several conditions at once, threads ---------------


def _screen_models():
    """The shipped campaign's base wing at two speeds, Kalman LQR + piezo damping and open
    loop (8 + 8 modes): [(screen state space, F, estimator), ...], v_max, period."""
    sc = load_scenario(scenarios_dir() / "uav_gust_1cos.toml")
    var = next(v for v in sc.variants if v.name == "lqr+piezo_damping")
    models = []
    for speed in (23.0, 27.0):
        wing = sc.wing_for(var)
        wing = dataclasses.replace(wing, aero=dataclasses.replace(wing.aero, speed_m_s=speed))
        design = ModalModel(wing, sc.design_bending_modes, sc.design_torsion_modes)
        plant = aeroelastic_state_space(design, wing.aero, sc.spanwise)
        ctrl = make_controller(var.controller, design, plant, file="t", field="v")
        model = ModalModel(wing, 8, 8)
        screen = aeroelastic_root_state_space(model, wing.aero, sc.spanwise)
        P = design_projection(model, design.nb, design.nt)
        Z = np.zeros_like(P)
        F, est = _screen_law(ctrl, plant, np.block([[P, Z], [Z, P]]), screen)
        models += [(screen, F, est), (screen, None, None)]
    return sc, models, model.v_max_v, var.controller.period_s


def _conditions(models, v_max, period, dt_s, offsets=(0.0,)):
    return [
        linear_condition(
            ss,
            dt_s,
            feedback=F,
            v_max_v=v_max,
            control_period_s=period if F is not None else None,
            estimator=est,
            output_offsets_s=offsets,
        )  # fmt: skip
        for ss, F, est in models
    ]


def _screen_conditions(dt_s, offsets=(0.0,)):
    """:func:`_screen_models` as linear conditions stepping at ``dt_s``."""
    sc, models, v_max, period = _screen_models()
    return sc, _conditions(models, v_max, period, dt_s, offsets), period


def _gusts(sc, dt_s, n_steps, amplitudes):
    t = np.arange(n_steps) * dt_s
    base = np.asarray(build_gust(sc, 0).velocity_m_s(t))
    return np.column_stack([a * base for a in amplitudes])


def test_sub_step_samples_equal_a_finer_step_and_conditions_do_not_mix():
    """Outputs at the 2 ms record instants from a 5 ms screen (exact ZOH transition to each
    offset) equal a 1 ms screen with the controller every 5 steps, to round-off; four
    conditions stepped together give each one's own envelope (the gust amplitudes differ
    per condition, so a mix-up of conditions cannot go unseen); with the voltage clip
    active in the larger gusts."""
    from avc_mj.modal.linear_campaign import output_offsets_s, sample_mask

    sample_s, duration = 0.002, 2.0
    sc, _, period = _screen_conditions(0.005)
    offsets = output_offsets_s(period, sample_s)
    assert offsets == pytest.approx([0.0, 0.001, 0.002, 0.003, 0.004], abs=1e-15)
    _, coarse, _ = _screen_conditions(period, offsets)
    _, fine, _ = _screen_conditions(0.001)
    n_c, n_f = int(round(duration / period)), int(round(duration / 0.001))
    amps = [[0.2, 1.0, 40.0], [0.5, 3.0, 60.0], [0.1, 2.0, 30.0], [1.0, 4.0, 80.0]]
    g_c = [_gusts(sc, period, n_c, a) for a in amps]
    g_f = [np.repeat(g, 5, axis=0) for g in g_c]  # the same held gust on the 1 ms grid
    mask_c = sample_mask(n_c, period, offsets, sample_s)
    mask_f = sample_mask(n_f, 0.001, (0.0,), sample_s)
    env_c = batch_envelope(coarse, g_c, mask_c)
    env_f = batch_envelope(fine, g_f, mask_f)
    alone = [batch_envelope([c], [g], mask_c)[0] for c, g in zip(coarse, g_c, strict=True)]
    saturated = 0
    for ec, ef, ea in zip(env_c, env_f, alone, strict=True):
        for name, values in ec.items():
            scale = max(np.max(np.abs(values)), 1e-12)
            assert values == pytest.approx(ef[name], abs=1e-9 * scale), name
            assert values == pytest.approx(ea[name], abs=1e-12 * scale), name
        if "voltage_v_max" in ec:
            saturated += int(np.sum(ec["voltage_v_max"] >= 1500.0 - 1e-9))
    print(f"cases at the 1500 V clip: {saturated}")
    assert saturated >= 2  # the clip is exercised


def test_balanced_truncation_error_bound_and_the_reduced_screen():
    """The square-root balancing on a random stable system: the H-infinity error of the
    truncation (on a frequency grid) stays below twice the sum of the discarded Hankel
    singular values; on the screen's wing the reduced model keeps every envelope within
    1e-3 of its size."""
    from avc_mj.modal.linear_campaign import reduce_screen_models
    from avc_mj.modal.reduction import balance

    rng = np.random.default_rng(4)
    n = 12
    A = rng.normal(size=(n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    B, C = rng.normal(size=(n, 2)), rng.normal(size=(3, n))
    bal = balance(A, B, C)
    # the weights of balance(): each row by its RMS response, each column by its energy
    lyap = scipy.linalg.solve_continuous_lyapunov
    P = lyap(A, -B @ B.T)
    Cw = C / np.sqrt(np.einsum("ij,jk,ik->i", C, P, C))[:, None]
    Q = lyap(A.T, -Cw.T @ Cw)
    Bw = B / np.sqrt(np.einsum("ji,jk,ki->i", B, Q, B))
    for r in (4, 7):
        T, Ti = bal.truncate(r)
        Ar, Br, Cr = T @ A @ Ti, T @ Bw, Cw @ Ti
        err = 0.0
        for w in np.concatenate([[0.0], np.geomspace(1e-3, 1e3, 400)]):
            g = Cw @ np.linalg.solve(1j * w * np.eye(n) - A, Bw)
            gr = Cr @ np.linalg.solve(1j * w * np.eye(r) - Ar, Br)
            err = max(err, np.linalg.norm(g - gr, 2))
        bound = 2.0 * bal.hankel_singular_values[r:].sum()
        print(f"order {r}: |G - G_r|_inf {err:.3e} <= 2 sum sigma {bound:.3e}")
        assert err <= bound * (1.0 + 1e-9)
    assert bal.order_for(1e-12) == n  # nothing is discarded at round-off level
    # the screen: reduced vs full, OL and Kalman CL, clip included
    sc, models, v_max, period = _screen_models()
    conds = _conditions(models, v_max, period, period)
    n_steps = int(round(3.0 / period))
    gusts = [_gusts(sc, period, n_steps, [1.0, 30.0]) for _ in conds]
    full = batch_envelope(conds, gusts)
    reduced, order = reduce_screen_models(models, REDUCTION_RTOL)
    assert order is not None and order < models[0][0].nstates
    red = _conditions(reduced, v_max, period, period)
    env_r = batch_envelope(red, gusts)
    worst = 0.0
    for ef, er in zip(full, env_r, strict=True):
        for name, values in ef.items():
            scale = max(np.max(np.abs(values)), 1e-12)
            worst = max(worst, float(np.max(np.abs(er[name] - values)) / scale))
    print(f"order {order} of {models[0][0].nstates}: worst envelope change {worst:.2e}")
    assert worst < 1e-3


def test_threaded_screen_equals_one_thread():
    from avc_mj.modal.linear_campaign import threaded_envelopes

    sc, conds, period = _screen_conditions(0.005)
    n_steps = int(round(2.0 / period))
    gusts = [_gusts(sc, period, n_steps, [0.5 * (k + 1), 20.0]) for k in range(len(conds))]
    one = batch_envelope(conds, gusts)
    two = threaded_envelopes(conds, gusts, threads=2)
    for a, b in zip(one, two, strict=True):
        for name, values in a.items():
            scale = max(np.max(np.abs(values)), 1e-12)
            assert b[name] == pytest.approx(values, abs=1e-12 * scale), name
