"""Gust fields (avc_mj.physics.gusts) vs closed forms, the regulation and spectral statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.physics.gusts import (
    DrydenVertical,
    OneMinusCosine,
    Sinusoid,
    SpanwiseDistribution,
    Step,
    TipForceHistory,
    gust_from_dict,
)

SPEED = 30.0  # test flight speed, m/s

# --- discrete gusts -------------------------------------------------------------------------


def test_one_minus_cosine_peak_support_and_duration() -> None:
    h, u_ds, start = 25.0, 8.0, 60.0
    g = OneMinusCosine(h, u_ds, start, speed_m_s=SPEED)
    t_peak = (start + h) / SPEED
    assert g.velocity_m_s(t_peak) == pytest.approx(u_ds, rel=1e-15)
    assert g.duration_s == pytest.approx(2 * h / SPEED, rel=1e-15)
    t = np.linspace(0.0, 10.0, 100_001)
    w = g.velocity_m_s(t)
    nonzero = t[w > 0.0]
    dt = t[1] - t[0]
    # w = 0 exactly at xi = 0 and xi = 2H, so the positive samples start one step later
    assert nonzero[0] == pytest.approx(start / SPEED, abs=1.5 * dt)
    assert nonzero[-1] - nonzero[0] == pytest.approx(g.duration_s, abs=2 * dt)
    xi = g.penetration_m(t)
    assert np.all(w[(xi < 0.0) | (xi > 2 * h)] == 0.0)
    assert w.max() == pytest.approx(u_ds, rel=1e-6)
    # half-way up the ramp: U/2 (1 - cos(pi/2)) = U/2
    assert g.velocity_m_s((start + h / 2) / SPEED) == pytest.approx(u_ds / 2, rel=1e-12)


def test_forward_strip_meets_the_gust_first() -> None:
    g = OneMinusCosine(10.0, 5.0, 30.0, speed_m_s=SPEED)
    t = 0.9 * 30.0 / SPEED  # the reference point is still 3 m short of the front
    assert g.velocity_m_s(t, 0.0) == 0.0
    assert g.velocity_m_s(t, 4.0) > 0.0  # 4 m ahead: 1 m inside


def test_regulation_velocity_matches_hand_computation() -> None:
    # 14 CFR 25.341(a)(4): U_ds = U_ref F_g (H/350)^(1/6), H in ft. H = 100 ft = 30.48 m.
    u_ref, f_g = 17.07, 0.8
    g = OneMinusCosine.from_regulation(30.48, u_ref, f_g, speed_m_s=SPEED)
    hand = 17.07 * 0.8 * (100.0 / 350.0) ** (1.0 / 6.0)  # = 11.0829... m/s
    assert g.design_velocity_m_s == pytest.approx(hand, rel=1e-12)
    assert g.design_velocity_m_s == pytest.approx(11.08269, rel=1e-5)
    top = OneMinusCosine.from_regulation(350 * 0.3048, u_ref, f_g, speed_m_s=SPEED)
    assert top.design_velocity_m_s == pytest.approx(u_ref * f_g, rel=1e-12)
    # EAS -> TAS at a quarter of sea-level density doubles the velocity
    high = OneMinusCosine.from_regulation(
        30.48, u_ref, f_g, speed_m_s=SPEED, air_density_ratio=0.25
    )
    assert high.design_velocity_m_s == pytest.approx(2 * hand, rel=1e-12)
    with pytest.raises(ConfigError, match="gradient_m"):
        OneMinusCosine.from_regulation(5.0, u_ref, f_g, speed_m_s=SPEED)
    with pytest.raises(ConfigError, match="flight_profile_alleviation"):
        OneMinusCosine.from_regulation(30.48, u_ref, 1.5, speed_m_s=SPEED)


def test_sinusoid_wavelength_and_frequency_forms() -> None:
    amp, freq = 2.0, 1.5
    by_f = Sinusoid(amp, frequency_hz=freq, speed_m_s=SPEED)
    by_lambda = Sinusoid(amp, wavelength_m=SPEED / freq, speed_m_s=SPEED)
    t = np.linspace(0.0, 4.0, 401)
    np.testing.assert_allclose(by_f.velocity_m_s(t), by_lambda.velocity_m_s(t), atol=1e-12)
    assert by_f.velocity_m_s(0.25 / freq) == pytest.approx(amp, rel=1e-12)
    np.testing.assert_allclose(by_f.velocity_m_s(t + 1 / freq), by_f.velocity_m_s(t), atol=1e-12)
    assert by_f.velocity_m_s(-0.1) == 0.0
    with pytest.raises(ConfigError):
        Sinusoid(amp, wavelength_m=3.0, frequency_hz=1.0, speed_m_s=SPEED)


def test_step() -> None:
    g = Step(3.0, 15.0, speed_m_s=SPEED)
    np.testing.assert_array_equal(g.velocity_m_s([0.0, 0.49, 0.5, 10.0]), [0.0, 0.0, 3.0, 3.0])


@settings(max_examples=60, deadline=None)
@given(
    t=st.floats(-5.0, 20.0),
    x=st.floats(-10.0, 10.0),
    start=st.floats(0.0, 100.0),
)
def test_frozen_field_convention(t: float, x: float, start: float) -> None:
    """A strip x ahead sees at t what the reference point sees at t + x / V."""
    for g in (
        OneMinusCosine(40.0, 5.0, start, speed_m_s=SPEED),
        Sinusoid(1.0, wavelength_m=33.0, start_m=start, speed_m_s=SPEED),
    ):
        assert g.velocity_m_s(t, x) == pytest.approx(g.velocity_m_s(t + x / SPEED), abs=1e-9)


def test_spanwise_distributions() -> None:
    eta = np.array([0.0, 1.0 / 3.0, 0.5, 1.0])
    np.testing.assert_array_equal(SpanwiseDistribution().factor(eta), 1.0)
    np.testing.assert_allclose(SpanwiseDistribution("linear_root_to_tip").factor(eta), eta)
    cos = SpanwiseDistribution("cosine").factor(eta)
    np.testing.assert_allclose(cos, [1.0, math.sqrt(3) / 2, math.sqrt(0.5), 0.0], atol=1e-15)
    g = Step(2.0, speed_m_s=SPEED, spanwise="linear_root_to_tip")
    np.testing.assert_allclose(g.velocity_along_span_m_s(1.0, 0.0, eta), 2.0 * eta)
    with pytest.raises(ConfigError):
        SpanwiseDistribution("parabolic")
    with pytest.raises(ArgumentError):
        SpanwiseDistribution().factor([1.2])


def test_tip_force_history() -> None:
    step = TipForceHistory(force_n=50.0, hold_s=0.01, torque_nm=2.0)
    np.testing.assert_array_equal(step.force_n_at([-1e-3, 0.0, 0.01, 0.0101]), [0, 50, 50, 0])
    assert step.torque_nm_at(0.005) == 2.0
    ramp = TipForceHistory(force_n=50.0, hold_s=0.01, ramp_s=0.02)
    np.testing.assert_allclose(ramp.force_n_at([0.02, 0.03, 0.05]), [25.0, 0.0, 0.0], atol=1e-12)


# --- Dryden turbulence ----------------------------------------------------------------------

# Low-altitude UAV condition: MIL-F-8785C takes L_w = h below 1000 ft, so L = 100 m at
# about 100 m altitude; sigma is a parameter of the test, any value would do.
SIGMA, SCALE_L, DT, RECORD_S = 1.5, 100.0, 0.02, 10_000.0


@pytest.fixture(scope="module")
def dryden() -> DrydenVertical:
    return DrydenVertical(SIGMA, SCALE_L, SPEED, DT, RECORD_S, seed=7)


def test_dryden_discrete_model_is_exact(dryden: DrydenVertical) -> None:
    phi, q_d, c, p = dryden.discrete_model()
    # stationary output variance (Lyapunov) equals sigma^2: checks the filter gain and the
    # pi-intensity convention against the closed-form integral of Phi_w
    assert (c @ p @ c.T)[0, 0] == pytest.approx(SIGMA**2, rel=1e-10)
    # exact discretisation: Van Loan increment covariance = P - Phi P Phi^T
    np.testing.assert_allclose(q_d, p - phi @ p @ phi.T, rtol=1e-6, atol=1e-12 * np.abs(p).max())


def test_dryden_variance_within_three_standard_errors(dryden: DrydenVertical) -> None:
    w = dryden.samples_m_s
    # R(tau) = sigma^2 exp(-V tau / L) (1 - V tau / (2 L)); Var(mean w^2) ~ (2/T) int R^2 dtau
    # = (5/4) sigma^4 L / (V T): relative standard error sqrt(5 L / (4 V T)) = 2.0 %.
    rel_se = math.sqrt(5 * SCALE_L / (4 * SPEED * RECORD_S))
    rel_err = np.mean(w**2) / SIGMA**2 - 1.0
    print(f"Dryden variance error {rel_err:+.4f}, standard error {rel_se:.4f}")
    assert abs(rel_err) < 3 * rel_se


def test_dryden_welch_psd_matches_analytic(dryden: DrydenVertical) -> None:
    fs = 1.0 / DT
    f, psd = scipy.signal.welch(dryden.samples_m_s, fs=fs, nperseg=2**14)
    keep = f <= 5.0
    f, psd = f[keep], psd[keep]
    # exact samples of the continuous process: their spectrum is the aliased analytic one;
    # the alias tail beyond |k| = 200 is < 2 (f/fs)^2 / 200 = 1e-4 of the PSD at 5 Hz
    analytic = sum(dryden.psd_analytic_time(np.abs(f + k * fs)) for k in range(-200, 201))
    # corner V / (2 pi L) = 0.048 Hz; df = 0.003 Hz. A band B of a record T holds about B T
    # independent spectral estimates (2 B T degrees of freedom), so the mean Welch/analytic
    # ratio has a relative standard error c / sqrt(B T) with c ~ 1 for Hann windows at 50 %
    # overlap (40 seeds gave c = 0.91 .. 0.97, itself +-11 %). Tolerance: 3.5 SE with c = 1.1.
    for lo, hi in ((0.02, 0.2), (0.2, 2.0), (2.0, 5.0)):
        band = (f >= lo) & (f < hi)
        ratio = np.mean(psd[band] / analytic[band])
        tol = 3.5 * 1.1 / math.sqrt((hi - lo) * RECORD_S)
        print(f"Welch/analytic {lo}-{hi} Hz: {ratio:.4f} (tol {tol:.4f})")
        assert abs(ratio - 1.0) < tol


def test_dryden_psd_integrates_to_variance(dryden: DrydenVertical) -> None:
    # closed form: int_0^inf Phi_w dOmega = sigma^2 (int (1 + 3x^2)/(1 + x^2)^2 dx = pi)
    from scipy.integrate import quad

    total, _ = quad(dryden.psd_analytic_time, 0.0, np.inf, limit=200)
    assert total == pytest.approx(SIGMA**2, rel=1e-7)


def test_dryden_seed_determinism_and_interpolation() -> None:
    a = DrydenVertical(SIGMA, SCALE_L, SPEED, 0.01, 20.0, seed=3)
    b = DrydenVertical(SIGMA, SCALE_L, SPEED, 0.01, 20.0, seed=3)
    c = DrydenVertical(SIGMA, SCALE_L, SPEED, 0.01, 20.0, seed=4)
    np.testing.assert_array_equal(a.samples_m_s, b.samples_m_s)
    assert not np.allclose(a.samples_m_s, c.samples_m_s)
    mid = a.velocity_m_s(a.times_s[:-1] + 0.005)
    np.testing.assert_allclose(mid, 0.5 * (a.samples_m_s[:-1] + a.samples_m_s[1:]), atol=1e-12)
    assert a.velocity_m_s(-0.01) == 0.0 and a.velocity_m_s(20.5) == 0.0


# --- factory --------------------------------------------------------------------------------


def test_gust_from_dict_builds_each_type() -> None:
    kw = {"file": "s.toml", "field": "gust", "speed_m_s": SPEED}
    g = gust_from_dict(
        {"type": "one_minus_cosine", "gradient_m": 20, "design_velocity_m_s": 4}, **kw
    )
    assert isinstance(g, OneMinusCosine) and g.velocity_m_s(20 / SPEED) == pytest.approx(4.0)
    reg = gust_from_dict(
        {
            "type": "one_minus_cosine",
            "gradient_m": 30.48,
            "reference_velocity_m_s": 17.07,
            "flight_profile_alleviation": 0.8,
        },
        **kw,
    )
    assert reg.design_velocity_m_s == pytest.approx(17.07 * 0.8 * (100 / 350) ** (1 / 6))
    d = gust_from_dict(
        {
            "type": "dryden_vertical",
            "sigma_m_s": 1.0,
            "scale_length_m": 100.0,
            "dt_s": 0.01,
            "duration_s": 5.0,
            "seed": 1,
            "spanwise": "cosine",
        },
        **kw,
    )
    assert isinstance(d, DrydenVertical) and d.spanwise.kind == "cosine"
    s = gust_from_dict({"type": "sinusoid", "amplitude_m_s": 1.0, "frequency_hz": 2.0}, **kw)
    assert s.resolved_wavelength_m == pytest.approx(SPEED / 2.0)
    tip = gust_from_dict({"type": "tip_force", "force_n": 10.0, "hold_s": 0.01}, **kw)
    assert tip.force_n_at(0.0) == 10.0


def test_gust_from_dict_errors_name_file_field_and_nearest_key() -> None:
    kw = {"file": "s.toml", "field": "gust", "speed_m_s": SPEED}
    with pytest.raises(ConfigError, match="did you mean 'gradient_m'") as err:
        gust_from_dict(
            {"type": "one_minus_cosine", "gradiant_m": 20, "design_velocity_m_s": 4}, **kw
        )
    assert err.value.file == "s.toml" and err.value.field == "gust.gradiant_m"
    with pytest.raises(ConfigError, match="did you mean 'dryden_vertical'"):
        gust_from_dict({"type": "dryden_vertcal"}, **kw)
    with pytest.raises(ConfigError) as err:
        gust_from_dict({"type": "step"}, **kw)
    assert err.value.field == "gust.amplitude_m_s" and err.value.value is None
    with pytest.raises(ConfigError) as err:
        gust_from_dict(
            {"type": "step", "amplitude_m_s": 1.0, "start_m": -1.0, "speed_m_s": 1.0}, **kw
        )
    assert err.value.field == "gust.speed_m_s"
    with pytest.raises(ConfigError) as err:
        gust_from_dict(
            {"type": "one_minus_cosine", "gradient_m": -2, "design_velocity_m_s": 4}, **kw
        )
    assert err.value.file == "s.toml" and err.value.field == "gust.gradient_m"
    with pytest.raises(ConfigError, match="speed_m_s"):
        gust_from_dict({"type": "step", "amplitude_m_s": 1.0}, file="s.toml", field="gust")
    with pytest.raises(ConfigError, match="amplitude_m_s"):
        gust_from_dict({"type": "step", "amplitude_m_s": "big"}, **kw)
