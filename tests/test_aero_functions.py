"""Quasi-steady strip theory (avc_mj.physics.aero) vs hand formulas and its own linearisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from avc_mj.config.aero import AeroParams, AileronParams
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.physics.aero import (
    StripLoadEvaluator,
    StripLoads,
    aileron_derivatives,
    strip_loads,
    strip_loads_linear,
    strip_loads_steady,
)

# A test flight condition (not physics of the project; any finite values would do).
RHO = 1.2
SPEED = 25.0
SLOPE = 2.0 * math.pi
Q = 0.5 * RHO * SPEED**2  # hand-computed dynamic pressure
CHORD = np.array([1.0, 0.9, 0.8, 0.7])
EA = np.array([0.35, 0.4, 0.3, 0.25])


def params(**kw: object) -> AeroParams:
    base = {"rho_kg_m3": RHO, "speed_m_s": SPEED, "lift_slope_per_rad": SLOPE}
    base.update(kw)
    return AeroParams(**base)  # type: ignore[arg-type]


def zeros() -> np.ndarray:
    return np.zeros_like(CHORD)


def test_dynamic_pressure() -> None:
    assert params().dynamic_pressure_pa == pytest.approx(Q, rel=1e-15)


def test_steady_lift_is_q_c_a_alpha() -> None:
    alpha = 0.04
    loads = strip_loads(params(), CHORD, EA, zeros() + alpha, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(loads.lift_n_per_m, Q * CHORD * SLOPE * alpha, rtol=1e-13)
    # the same angle as rigid incidence, or as a gust w = V tan(alpha) ~ V alpha (linear model)
    by_incidence = strip_loads_steady(params(root_incidence_rad=alpha), CHORD, EA)
    np.testing.assert_allclose(by_incidence.lift_n_per_m, loads.lift_n_per_m, rtol=1e-13)
    by_gust = strip_loads(params(), CHORD, EA, 0.0, 0.0, 0.0, SPEED * alpha)
    np.testing.assert_allclose(by_gust.lift_n_per_m, loads.lift_n_per_m, rtol=1e-13)


def test_cl0_and_zero_lift_angle() -> None:
    cl0, alpha0 = 0.3, -0.02
    loads = strip_loads_steady(params(cl0=cl0, zero_lift_angle_rad=alpha0), CHORD, EA)
    np.testing.assert_allclose(loads.lift_n_per_m, Q * CHORD * (cl0 - SLOPE * alpha0), rtol=1e-13)


def test_moment_about_ea_is_lift_times_arm_plus_cm0() -> None:
    cm0, x_ac = -0.05, 0.25
    loads = strip_loads(params(cm0_ac=cm0), CHORD, EA, zeros() + 0.03, 0.0, 0.0, 0.0)
    arm_m = (EA - x_ac) * CHORD  # AC ahead of the EA: lift up gives a LE-up moment
    expected = loads.lift_n_per_m * arm_m + Q * CHORD**2 * cm0
    np.testing.assert_allclose(loads.moment_nm_per_m, expected, rtol=1e-13)
    assert np.all(loads.moment_nm_per_m[:3] > Q * CHORD[:3] ** 2 * cm0)  # EA aft of AC


def test_drag_is_q_c_cd0_and_independent_of_state() -> None:
    cd0 = 0.012
    loads = strip_loads(params(cd0=cd0), CHORD, EA, 0.1, -2.0, 3.0, 1.0)
    np.testing.assert_allclose(loads.drag_n_per_m, Q * CHORD * cd0, rtol=1e-14)


def test_linear_derivatives_match_hand_formulas() -> None:
    d = strip_loads_linear(params(noncirculatory_rate_terms=False), CHORD, EA)
    qca = Q * CHORD * SLOPE
    arm = (EA - 0.25) * CHORD
    rate_lever = (0.75 - EA) * CHORD
    np.testing.assert_allclose(d.dlift_dtwist, qca, rtol=1e-12)
    np.testing.assert_allclose(d.dlift_dplunge_rate, -qca / SPEED, rtol=1e-12)
    np.testing.assert_allclose(d.dlift_dgust, qca / SPEED, rtol=1e-12)
    np.testing.assert_allclose(d.dlift_dtwist_rate, qca * rate_lever / SPEED, rtol=1e-12)
    np.testing.assert_allclose(d.dmoment_dtwist, qca * arm, rtol=1e-12)
    np.testing.assert_allclose(d.dmoment_dplunge_rate, -qca * arm / SPEED, rtol=1e-12)
    np.testing.assert_allclose(d.dmoment_dtwist_rate, qca * arm * rate_lever / SPEED, rtol=1e-12)
    np.testing.assert_allclose(d.dmoment_dgust, qca * arm / SPEED, rtol=1e-12)


def test_linear_derivatives_equal_finite_differences_of_strip_loads() -> None:
    p = params(cl0=0.2, root_incidence_rad=0.05, cm0_ac=-0.03, cd0=0.01)
    rng = np.random.default_rng(0)
    state0 = [rng.normal(scale=s, size=CHORD.size) for s in (0.05, 0.5, 0.3, 1.0)]
    d = strip_loads_linear(p, CHORD, EA)
    lift_d = (d.dlift_dtwist, d.dlift_dtwist_rate, d.dlift_dplunge_rate, d.dlift_dgust)
    moment_d = (d.dmoment_dtwist, d.dmoment_dtwist_rate, d.dmoment_dplunge_rate, d.dmoment_dgust)
    h = 1e-3
    for k in range(4):
        plus = [v.copy() for v in state0]
        minus = [v.copy() for v in state0]
        plus[k] += h
        minus[k] -= h
        lp, lm = strip_loads(p, CHORD, EA, *plus), strip_loads(p, CHORD, EA, *minus)
        fd_lift = (lp.lift_n_per_m - lm.lift_n_per_m) / (2 * h)
        fd_moment = (lp.moment_nm_per_m - lm.moment_nm_per_m) / (2 * h)
        # affine model: central differences are exact up to round-off of |L| / h ~ 1e-13 / 1e-3
        np.testing.assert_allclose(fd_lift, lift_d[k], rtol=1e-8)
        np.testing.assert_allclose(fd_moment, moment_d[k], rtol=1e-8, atol=1e-9)


def test_pitch_rate_point_gives_no_rate_lift_when_it_is_the_elastic_axis() -> None:
    p = params(pitch_rate_point_chord=0.4, noncirculatory_rate_terms=False)
    d = strip_loads_linear(p, CHORD, 0.4)
    np.testing.assert_allclose(d.dlift_dtwist_rate, 0.0, atol=1e-12)


def test_noncirculatory_rate_terms_equal_theodorsen() -> None:
    """Theodorsen (1935) velocity terms with C(k) = 1, b = c/2, a = EA aft of mid-chord / b:
    L = 2πρVb[Vθ − ẇ + b(½ − a)θ̇] + πρb²Vθ̇,
    M_ea = b(a + ½)·L_circ − πρb³V(½ − a)θ̇  (lift slope 2π, aerodynamic centre c/4)."""
    d = strip_loads_linear(params(), CHORD, EA)
    b = CHORD / 2
    a = (EA * CHORD - b) / b
    l_rate_circ = 2 * math.pi * RHO * SPEED * b * b * (0.5 - a)
    np.testing.assert_allclose(
        d.dlift_dtwist_rate, l_rate_circ + math.pi * RHO * b**2 * SPEED, rtol=1e-12
    )
    np.testing.assert_allclose(
        d.dmoment_dtwist_rate,
        b * (a + 0.5) * l_rate_circ - math.pi * RHO * b**3 * SPEED * (0.5 - a),
        rtol=1e-12,
    )
    # at mid-chord elastic axis the two pitch-rate moments cancel exactly
    d_mid = strip_loads_linear(params(), CHORD, 0.5)
    np.testing.assert_allclose(d_mid.dmoment_dtwist_rate, 0.0, atol=1e-12)


def test_speed_zero_gives_zero_loads_without_division() -> None:
    p = params(speed_m_s=0.0, cl0=0.4, cd0=0.02, cm0_ac=-0.1, root_incidence_rad=0.1)
    with np.errstate(all="raise"):
        loads = strip_loads(p, CHORD, EA, 0.1, 5.0, -3.0, 2.0)
        d = strip_loads_linear(p, CHORD, EA)
    for arr in (loads.lift_n_per_m, loads.drag_n_per_m, loads.moment_nm_per_m, *d):
        np.testing.assert_array_equal(arr, 0.0)


def test_evaluator_writes_into_buffers_and_matches_strip_loads() -> None:
    p = params(cl0=0.1, cd0=0.01, cm0_ac=-0.02)
    ev = StripLoadEvaluator(p, CHORD, EA)
    out = StripLoads.empty(CHORD.size)
    buffers = (out.lift_n_per_m, out.drag_n_per_m, out.moment_nm_per_m)
    state = (zeros() + 0.02, zeros() - 0.3, zeros() + 0.5, 1.5)
    result = ev.evaluate(*state, out=out)
    assert result is out
    assert all(
        a is b
        for a, b in zip(
            buffers, (out.lift_n_per_m, out.drag_n_per_m, out.moment_nm_per_m), strict=True
        )
    )
    ref = strip_loads(p, CHORD, EA, *state)
    np.testing.assert_allclose(out.lift_n_per_m, ref.lift_n_per_m, rtol=1e-14)
    np.testing.assert_allclose(out.moment_nm_per_m, ref.moment_nm_per_m, rtol=1e-14)
    np.testing.assert_allclose(out.drag_n_per_m, ref.drag_n_per_m, rtol=1e-14)


def test_aileron_adds_a_tau_delta_on_covered_strips() -> None:
    aileron = AileronParams(start_m=0.5, end_m=2.0, effectiveness=0.5, deflection_rad=0.1)
    mask = aileron.coverage([0.0, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(mask, [0.5, 1.0, 0.0, 0.0], rtol=1e-15)
    p = params(aileron=aileron)
    loads = strip_loads_steady(p, CHORD, EA, aileron_mask=mask)
    np.testing.assert_allclose(loads.lift_n_per_m, Q * CHORD * SLOPE * 0.5 * 0.1 * mask, rtol=1e-13)
    dl, dm = aileron_derivatives(p, CHORD, EA, mask)
    np.testing.assert_allclose(dl, Q * CHORD * SLOPE * 0.5 * mask, rtol=1e-12)
    np.testing.assert_allclose(dm, dl * (EA - 0.25) * CHORD, rtol=1e-12)
    with pytest.raises(ArgumentError, match="aileron_mask"):
        strip_loads_steady(p, CHORD, EA)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("rho_kg_m3", 0.0),
        ("speed_m_s", -1.0),
        ("speed_m_s", float("nan")),
        ("aero_center_chord", 1.5),
        ("pitch_rate_point_chord", -0.1),
        ("cd0", float("inf")),
    ],
)
def test_bad_params_raise_config_error(field: str, value: float) -> None:
    with pytest.raises(ConfigError) as err:
        params(**{field: value})
    assert err.value.file == "<aero>"
    assert err.value.field == field


def test_bad_geometry_raises_config_error() -> None:
    with pytest.raises(ArgumentError, match="chord_m"):
        strip_loads(params(), -CHORD, EA, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ArgumentError, match="elastic_axis_chord"):
        strip_loads(params(), CHORD, EA + 1.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ArgumentError, match="chord_m"):
        strip_loads(params(), CHORD, EA, np.zeros(3), 0.0, 0.0, 0.0)
