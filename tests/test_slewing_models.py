"""Slewing beam: the file, the frequency equations, both models' modes, the rigid slew."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest
from scipy.optimize import brentq

from avc_mj.config.slewing import load_slewing, slewing_from_dict
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.mj.slewing import build_slewing, joint_modes_rad_s
from avc_mj.mj.slewing_sim import simulate_slew
from avc_mj.modal.slewing import SlewingModalModel
from avc_mj.modal.slewing_sim import simulate_modal_slew
from avc_mj.physics.slewing import (
    analytic_omegas_rad_s,
    clamped_tip_mass_equation,
    frequency_roots,
    motor_hub_torque_nm,
    nondimensional_parameters,
    rigid_slew_constant_torque,
    total_rigid_inertia_kg_m2,
)
from tests.conftest import REPO

LAB = REPO / "scenarios" / "slewing" / "lab_beam.toml"


@pytest.fixture(scope="module")
def cfg():
    return load_slewing(LAB)


def _raw() -> dict:
    with LAB.open("rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize(
    "table, key, value, field",
    [
        ("beam", "ei_nm2", -1.0, "beam.ei_nm2"),
        ("beam", "lenght_m", 1.0, "beam.lenght_m"),
        ("motor", "static_friction_nm", 0.001, "motor.static_friction_nm"),
        ("actuators", "starts_m", [0.02, 0.05, 0.72], "actuators.starts_m"),
        ("actuators", "starts_m", [0.02, 0.36, 1.15], "actuators.starts_m"),
        ("sensors", "starts_m", [0.10, 0.56, 0.90], "sensors.starts_m[0]"),
        ("model", "modes", 30, "model.modes"),
    ],
)
def test_bad_fields_name_file_field_value(table, key, value, field):
    data = copy.deepcopy(_raw())
    data[table][key] = value
    if key == "lenght_m":
        data["beam"].pop("length_m")
        data["beam"]["length_m"] = 1.2
    with pytest.raises(ConfigError) as err:
        slewing_from_dict(data, source="lab.toml")
    assert err.value.field == field and err.value.file == "lab.toml"


def test_determinant_reduces_to_textbook_tip_mass_equation(cfg):
    """Without tip inertia the 4x4 determinant's roots solve the closed-form equation."""
    c0 = cfg.with_beam(tip_inertia_kg_m2=0.0)
    mu = nondimensional_parameters(c0)["mu"]
    lam = frequency_roots(c0, "clamped", 4)
    closed = [brentq(clamped_tip_mass_equation, x - 0.05, x + 0.05, args=(mu,)) for x in lam]
    print("clamped lambda_n (no tip inertia):", lam, "closed form:", closed)
    assert np.allclose(lam, closed, rtol=1e-12)
    # no tip mass: the cantilever roots 1.8751, 4.6941 (cos λ cosh λ = −1)
    bare = frequency_roots(cfg.with_beam(tip_mass_kg=0.0, tip_inertia_kg_m2=0.0), "clamped", 2)
    assert np.allclose(bare, [1.875104068711961, 4.694091132974175], rtol=1e-12)
    with pytest.raises(ArgumentError):
        frequency_roots(cfg, "loose", 2)


@pytest.mark.parametrize("hub", ["clamped", "free"])
def test_modal_frequencies_equal_analytic(cfg, hub):
    """Galerkin (16 Legendre functions) vs the transcendental equation: 1e-6."""
    analytic = analytic_omegas_rad_s(cfg, hub, 5)
    modal = SlewingModalModel(cfg).omegas_rad_s(hub)[:5]
    err = np.abs(modal / analytic - 1.0)
    print(f"{hub}: analytic {analytic} rad/s, modal rel. error {err}")
    assert err.max() < 1e-6


@pytest.mark.parametrize("hub", ["clamped", "free"])
def test_mujoco_frequencies_within_half_percent_at_32_segments(cfg, hub):
    analytic = analytic_omegas_rad_s(cfg, hub, 3)
    mj = joint_modes_rad_s(build_slewing(cfg, 32), hub)[:3]
    err = mj / analytic - 1.0
    print(f"{hub}: MuJoCo N=32 rel. error {err}")
    assert np.abs(err).max() < 5e-3
    # second order: halving the segments quadruples the error (within 5 %)
    err16 = joint_modes_rad_s(build_slewing(cfg, 16), hub)[:3] / analytic - 1.0
    assert np.allclose(err16 / err, 4.0, rtol=0.05)


@pytest.mark.parametrize("volts", [1.2, -2.0])
def test_rigid_slew_matches_closed_form(cfg, volts):
    """Constant motor voltage, Coulomb + viscous friction: θ(t) of J θ̈ + C_v θ̇ + C_c = τ.

    Modal with no flexible mode is the closed form up to RK4 round-off (1e-9). MuJoCo (arm
    welded) integrates the viscous term with Euler (first order, dt/T_m = 3e-4 per unit
    time constant) and its dry friction is a soft constraint: 0.2 % of the final angle.
    """
    tau = motor_hub_torque_nm(cfg.motor, volts)
    j = total_rigid_inertia_kg_m2(cfg)
    law = lambda t, m: np.array([volts])  # noqa: E731
    mj = simulate_slew(build_slewing(cfg, 8, rigid_arm=True), 2.0, law)
    md = simulate_modal_slew(SlewingModalModel(cfg, modes=0), 2.0, law)
    closed, _ = rigid_slew_constant_torque(mj.t_s, j, cfg.motor, tau)
    e_mj = np.max(np.abs(mj.signal("theta_rad") - closed))
    e_md = np.max(np.abs(md.signal("theta_rad") - closed))
    print(
        f"v_m = {volts} V, tau = {tau} N m: final {closed[-1]:.6f} rad; max error MuJoCo "
        f"{e_mj:.3e} rad, modal {e_md:.3e} rad"
    )
    assert e_md < 1e-9
    assert e_mj < 2e-3 * abs(closed[-1])


def test_hub_stays_put_below_static_friction(cfg):
    """Commanded hub torque between C_c and r T_f: the hub does not move (both models)."""
    volts = 0.7
    tau = motor_hub_torque_nm(cfg.motor, volts)
    assert cfg.motor.coulomb_nm < tau < cfg.motor.breakaway_nm
    law = lambda t, m: np.array([volts])  # noqa: E731
    mj = simulate_slew(build_slewing(cfg, 8), 2.0, law)
    md = simulate_modal_slew(SlewingModalModel(cfg), 2.0, law)
    creep = np.max(np.abs(mj.signal("theta_rad")))
    print(
        f"tau = {tau} N m (C_c {cfg.motor.coulomb_nm}, r T_f {cfg.motor.breakaway_nm}):"
        f" MuJoCo creep {creep:.2e} rad in 2 s, modal {np.max(np.abs(md.signal('theta_rad')))}"
    )
    assert np.max(np.abs(md.signal("theta_rad"))) == 0.0
    # soft constraint at its stiffest (time constant 2 dt): below one count of a 4096-line
    # encoder, 2π/4096 = 1.5e-3 rad
    assert creep < 2 * np.pi / 4096
    assert np.allclose(mj.signal("friction_nm")[100:], tau, rtol=1e-3)
