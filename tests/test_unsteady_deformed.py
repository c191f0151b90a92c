"""Flutter about a deformed equilibrium (MuJoCo chain with lag hinges): the equilibrium
against closed forms (linear cantilever, the elastica of a tip dead load, gravity sag with
the apparent mass's weight cancelled), the small-load limit of the flutter speed, and the
modal model's linear static deflection."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import scipy.integrate
from conftest import WINGS

from avc_mj.analysis import stability as st
from avc_mj.config.tomlcheck import load_toml
from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.mj.build import build_wing
from avc_mj.mj.unsteady import add_lag_states, deformed_equilibrium, with_tip_dead_load
from avc_mj.mj.unsteady_callback import make_callback

HALE = WINGS / "patil_hale_flutter_wing.toml"
GOLAND = WINGS / "goland_wing.toml"
G = 9.80665  # standard gravity (ISO 80000-3)


def _tip_z(wm, qpos: np.ndarray) -> float:
    d = mujoco.MjData(wm.model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(wm.model, d)
    return float(d.site_xpos[wm.tip_site_id][2])


def _equilibrium_tip(wing, segments: int, speed_m_s: float, load_n: float, gravity: float = 0.0):
    params = replace(wing.aero, speed_m_s=speed_m_s)
    wm = add_lag_states(build_wing(wing, segments, gravity_m_s2=gravity), params)
    cb = with_tip_dead_load(make_callback(wm, params), load_n)
    qpos, act = deformed_equilibrium(cb)
    return _tip_z(wm, qpos), wm, qpos, act


def elastica_tip_m(load_n: float, ei_nm2: float, span_m: float) -> float:
    """Vertical tip displacement of an inextensible cantilever under a vertical tip dead load:
    EI θ'' = −F cos θ, θ(0) = 0, θ'(L) = 0 (scipy.integrate.solve_bvp), w = ∫ sin θ ds."""
    s = np.linspace(0.0, span_m, 201)

    def rhs(_s, y):
        return np.vstack([y[1], -load_n / ei_nm2 * np.cos(y[0]), np.sin(y[0])])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2]])

    guess = np.zeros((3, s.size))
    sol = scipy.integrate.solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert sol.success
    return float(sol.sol(span_m)[2])


def test_tip_dead_load_equilibrium_is_the_elastica() -> None:
    wing = load_wing(HALE)
    ei, span = wing.structure.sections[0].ei_flap_nm2, wing.span_m
    small, *_ = _equilibrium_tip(wing, 16, 0.5, 0.5)
    linear = 0.5 * span**3 / (3 * ei)
    print(f"0.5 N: tip {small:.6f} m, F L^3 / 3EI = {linear:.6f} m")
    assert small == pytest.approx(linear, rel=2e-3)
    big = [_equilibrium_tip(wing, n, 0.5, 30.0)[0] for n in (8, 16)]
    exact = elastica_tip_m(30.0, ei, span)
    print(f"30 N: tip {big[0]:.4f} (8 seg), {big[1]:.4f} (16 seg), elastica {exact:.4f} m")
    assert big[1] == pytest.approx(exact, rel=2e-3)
    assert abs(big[1] - exact) < abs(big[0] - exact)  # converging with the segment count


def test_gravity_sag_with_apparent_mass_weight_cancelled() -> None:
    """Goland at 0.5 m/s under gravity: sag m g L^4 / (8 EI) of the structure alone, though
    the bodies carry the apparent mass pi rho b^2 (9 % of m) too."""
    data = load_toml(GOLAND)
    data["aero"]["theory"] = "unsteady"
    wing = wing_from_dict(data, source="<goland unsteady>")
    sec = wing.structure.sections[0]
    tip, wm, *_ = _equilibrium_tip(wing, 16, 0.5, 0.0, gravity=G)
    closed = -sec.mass_per_length_kg_m * G * wing.span_m**4 / (8 * sec.ei_flap_nm2)
    print(f"Goland sag {tip:.6e} m, closed form {closed:.6e} m")
    assert tip == pytest.approx(closed, rel=2e-3)


def test_small_preload_gives_the_unloaded_flutter_speed_and_linear_modal_tip() -> None:
    wing = load_wing(HALE)
    speeds = [30.0, 35.0]
    plain = st.flutter_speed(st.MujocoSystem(wing, 8), speeds, resolution_m_s=1e-3)
    loaded = st.analyze(wing, speeds, "mujoco", 1e-3, segments=8, preload=st.Preload(0.01))
    assert loaded.flutter.speed_m_s == pytest.approx(plain.speed_m_s, abs=5e-3)
    assert loaded.flutter.tip_displacement_m > 0.0
    modal = st.analyze(
        wing, speeds, "modal", 1e-3, bending_modes=4, torsion_modes=4, preload=st.Preload(0.01)
    )
    tip_mj = loaded.flutter.tip_displacement_m
    print(
        f"flutter {plain.speed_m_s:.3f} m/s unloaded, {loaded.flutter.speed_m_s:.3f} at 0.01 N; "
        f"tip {tip_mj:.3e} (MuJoCo) vs {modal.flutter.tip_displacement_m:.3e} m (modal)"
    )
    # linear regime: the two models' static tip deflections agree (both with the aero load)
    assert modal.flutter.tip_displacement_m == pytest.approx(tip_mj, rel=2e-2)
    assert math.isfinite(modal.flutter.speed_m_s)
