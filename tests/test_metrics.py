"""Response metrics and damping identification against analytic signals.

The free decays are exact sums of damped sinusoids, so every identified frequency and damping
ratio has an exact answer; noisy cases use a fixed seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from avc_mj.analysis.metrics import (
    dominant_mode,
    identify_dominant_ls,
    identify_modes_era,
    response_metrics,
    voltage_metrics,
)
from avc_mj.core.errors import ArgumentError

DT_S = 0.01  # 19 samples per period of the 33 rad/s mode, Nyquist 314 rad/s
T_END_S = 20.0  # 9.5 periods of the 3 rad/s mode (it decays to exp(-0.6) = 55 %)
SLOW = (3.0, 0.01, 1.0, 0.3)  # omega_rad_s, zeta, amplitude, phase_rad
FAST = (33.0, 0.05, 0.5, -1.0)
NOISE = 1e-3  # standard deviation, 0.1 % of the slow amplitude
SEED = 20240611


def decay(t_s: np.ndarray, omega: float, zeta: float, amp: float, phase: float) -> np.ndarray:
    """A exp(-zeta omega t) cos(omega sqrt(1 - zeta^2) t + phase)."""
    wd = omega * math.sqrt(1.0 - zeta**2)
    return amp * np.exp(-zeta * omega * t_s) * np.cos(wd * t_s + phase)


@pytest.fixture
def t_s() -> np.ndarray:
    return np.arange(round(T_END_S / DT_S) + 1) * DT_S


@pytest.fixture
def two_modes(t_s: np.ndarray) -> np.ndarray:
    return decay(t_s, *SLOW) + decay(t_s, *FAST)


@pytest.fixture
def noisy_two_modes(two_modes: np.ndarray) -> np.ndarray:
    return two_modes + NOISE * np.random.default_rng(SEED).standard_normal(two_modes.size)


def by_frequency(modes, omega: float):
    """The identified mode nearest to omega."""
    return min(modes, key=lambda m: abs(m.omega_rad_s - omega))


# ---- ERA -------------------------------------------------------------------------------


def test_era_noise_free_two_modes_exact(t_s, two_modes):
    modes = identify_modes_era(t_s, two_modes, 2)
    assert len(modes) == 2
    for omega, zeta, amp, phase in (SLOW, FAST):
        m = by_frequency(modes, omega)
        print(f"ERA exact: omega {m.omega_rad_s:.12f} zeta {m.damping_ratio:.12f}")
        assert m.omega_rad_s == pytest.approx(omega, rel=1e-6)
        assert m.damping_ratio == pytest.approx(zeta, rel=1e-6)
        assert m.amplitude[0] == pytest.approx(amp, rel=1e-6)
        assert m.phase_rad[0] == pytest.approx(phase, abs=1e-6)
    # sorted by contribution: the slow mode has the larger amplitude
    assert modes[0].omega_rad_s == pytest.approx(SLOW[0], rel=1e-6)
    # the modes rebuild the record
    rebuilt = sum(m.signal(t_s)[:, 0] for m in modes)
    np.testing.assert_allclose(rebuilt, two_modes, atol=1e-9)


def test_era_noisy_two_modes(t_s, noisy_two_modes):
    modes = identify_modes_era(t_s, noisy_two_modes, 2)
    for omega, zeta, _, _ in (SLOW, FAST):
        m = by_frequency(modes, omega)
        print(f"ERA noisy: omega {m.omega_rad_s:.6f} ({omega}) zeta {m.damping_ratio:.6f} ({zeta})")
        assert m.omega_rad_s == pytest.approx(omega, rel=1e-3)
        assert m.damping_ratio == pytest.approx(zeta, rel=0.02)


def test_era_two_channels_mixed_units(t_s):
    # channel 1 in metres, channel 2 a thousand times smaller (radians, say), other shapes
    y = np.column_stack(
        [
            decay(t_s, *SLOW) + decay(t_s, *FAST),
            1e-3 * (decay(t_s, SLOW[0], SLOW[1], 0.2, SLOW[3]) - decay(t_s, *FAST[:2], 1.0, 0.5)),
        ]
    )
    modes = identify_modes_era(t_s, y, 2)
    slow, fast = by_frequency(modes, SLOW[0]), by_frequency(modes, FAST[0])
    for m, (omega, zeta, *_), amps in ((slow, SLOW, [1.0, 2e-4]), (fast, FAST, [0.5, 1e-3])):
        assert m.omega_rad_s == pytest.approx(omega, rel=1e-6)
        assert m.damping_ratio == pytest.approx(zeta, rel=1e-6)
        np.testing.assert_allclose(m.amplitude, amps, rtol=1e-6)
    # -cos(x + 0.5) = cos(x + 0.5 - pi): the shape sign is in the phase
    assert math.remainder(fast.phase_rad[1] - (0.5 - math.pi), 2 * math.pi) == pytest.approx(
        0.0, abs=1e-6
    )


def test_era_offset_and_release_time(t_s):
    # held at a static deflection until t = 2 s, then a decay about an offset of 0.7
    t_rel = 2.0
    tau = np.clip(t_s - t_rel, 0.0, None)
    y = 0.7 + decay(tau, *SLOW) + decay(tau, *FAST)
    y[t_s < t_rel] = 5.0
    modes = identify_modes_era(t_s, y, 2, t_start_s=t_rel, offset=True)
    assert len(modes) == 2
    for omega, zeta, amp, _ in (SLOW, FAST):
        m = by_frequency(modes, omega)
        assert m.omega_rad_s == pytest.approx(omega, rel=1e-6)
        assert m.damping_ratio == pytest.approx(zeta, rel=1e-6)
        assert m.amplitude[0] == pytest.approx(amp, rel=1e-6)


def test_era_nearly_uniform_sampling_is_resampled(t_s):
    jitter = DT_S * 1e-3 * np.random.default_rng(SEED).uniform(-1.0, 1.0, t_s.size)
    tj = t_s + jitter
    y = decay(tj, *SLOW) + decay(tj, *FAST)
    modes = identify_modes_era(tj, y, 2)
    # linear interpolation moves samples by <= 1e-3 dt: an error of order
    # (omega dt)^2 * 1e-3 in the samples, far inside these bounds
    for omega, zeta, _, _ in (SLOW, FAST):
        m = by_frequency(modes, omega)
        assert m.omega_rad_s == pytest.approx(omega, rel=1e-4)
        assert m.damping_ratio == pytest.approx(zeta, rel=0.01)


# ---- LS --------------------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.01, 0.2])
def test_ls_single_decay_noise_free(zeta):
    t = np.arange(1001) * DT_S
    y = 0.3 + decay(t, 5.0, zeta, 1.2, 0.8)
    fit = identify_dominant_ls(t, y)
    assert fit["omega_rad_s"] == pytest.approx(5.0, rel=1e-6)
    assert fit["damping_ratio"] == pytest.approx(zeta, rel=1e-6)
    assert fit["amplitude"] == pytest.approx(1.2, rel=1e-6)
    assert fit["phase_rad"] == pytest.approx(0.8, abs=1e-6)
    assert fit["offset"] == pytest.approx(0.3, abs=1e-6)
    assert fit["residual_rms"] < 1e-9


def test_ls_single_decay_noisy():
    t = np.arange(1001) * DT_S
    rng = np.random.default_rng(SEED)
    y = 0.3 + decay(t, 5.0, 0.02, 1.0, 0.0) + NOISE * rng.standard_normal(t.size)
    fit = identify_dominant_ls(t, y)
    print(f"LS noisy: omega {fit['omega_rad_s']:.6f} zeta {fit['damping_ratio']:.6f}")
    assert fit["omega_rad_s"] == pytest.approx(5.0, rel=1e-3)
    assert fit["damping_ratio"] == pytest.approx(0.02, rel=0.02)
    # the residual is the noise itself
    assert fit["residual_rms"] == pytest.approx(NOISE, rel=0.1)


# ---- dominant mode ---------------------------------------------------------------------


@pytest.mark.parametrize(("band", "mode"), [((1.0, 10.0), SLOW), ((10.0, 100.0), FAST)])
def test_dominant_mode_in_band_noisy(t_s, noisy_two_modes, band, mode):
    d = dominant_mode(t_s, noisy_two_modes, band_rad_s=band)
    print(f"band {band}: {d}")
    assert d["method"] == "era"
    assert d["omega_rad_s"] == pytest.approx(mode[0], rel=1e-3)
    assert d["damping_ratio"] == pytest.approx(mode[1], rel=0.02)
    assert d["ls_omega_rad_s"] == pytest.approx(mode[0], rel=1e-3)
    assert d["ls_damping_ratio"] == pytest.approx(mode[1], rel=0.02)
    assert d["agreed"]


def test_dominant_mode_without_band_is_largest(t_s, two_modes):
    d = dominant_mode(t_s, two_modes)
    assert d["omega_rad_s"] == pytest.approx(SLOW[0], rel=1e-6)
    assert d["damping_ratio"] == pytest.approx(SLOW[1], rel=1e-6)
    assert d["omega_rel_diff"] < 1e-6 and d["damping_rel_diff"] < 1e-6


def test_dominant_mode_falls_back_to_ls_for_a_weak_mode(t_s, two_modes):
    weak = (80.0, 0.02, 0.02, 0.5)
    y = two_modes + decay(t_s, *weak)
    # n_modes = 2 realises only the two strong modes; the weak one is fitted after them
    d = dominant_mode(t_s, y, band_rad_s=(60.0, 100.0), n_modes=2)
    assert d["method"] == "ls"
    assert math.isnan(d["omega_rel_diff"])
    assert d["omega_rad_s"] == pytest.approx(weak[0], rel=0.01)
    # with n_modes = 1 the remainder is dominated by the 33 rad/s mode: refused
    with pytest.raises(ArgumentError, match="band_rad_s"):
        dominant_mode(t_s, y, band_rad_s=(60.0, 100.0), n_modes=1)


# ---- response metrics ------------------------------------------------------------------


def test_sine_peak_and_rms_over_whole_periods():
    amp, omega = 2.5, 2.0 * math.pi * 1.5
    t = np.linspace(0.0, 4.0 * 2.0 * math.pi / omega, 4 * 64 + 1)  # crest at sample 16
    r = response_metrics(t, amp * np.sin(omega * t))
    assert r["peak"] == pytest.approx(amp, rel=1e-6)
    assert r["peak_time_s"] == pytest.approx(t[16], abs=1e-12)
    assert r["rms"] == pytest.approx(amp / math.sqrt(2.0), rel=1e-6)
    # the record ends at a zero: |y| last leaves the 5 % band arcsin(0.05) / omega before it
    # (sin is almost linear there, so the interpolated crossing is far better than a sample)
    assert r["settled"]
    expected = t[-1] - math.asin(0.05) / omega
    assert r["settling_time_s"] == pytest.approx(expected, abs=1e-3 * (t[1] - t[0]))
    # ending on a crest instead, it never settles: the record end is reported
    r = response_metrics(t[:-16], amp * np.sin(omega * t[:-16]))
    assert not r["settled"]
    assert r["settling_time_s"] == pytest.approx(t[-17], abs=1e-12)


@pytest.mark.parametrize("t_start_s", [0.0, 2.0])
def test_settling_time_of_exponential(t_start_s):
    zeta, omega = 0.02, 10.0
    t = np.arange(3001) * DT_S
    y = np.where(t < t_start_s, 10.0, np.exp(-zeta * omega * (t - t_start_s)))
    r = response_metrics(t, y, settle_fraction=0.05, t_start_s=t_start_s)
    analytic = -math.log(0.05) / (zeta * omega)
    print(f"settling {r['settling_time_s']:.6f} s, analytic {analytic:.6f} s")
    assert r["settled"]
    assert r["peak"] == pytest.approx(1.0, rel=1e-12)
    assert abs(r["settling_time_s"] - analytic) <= DT_S


def test_nonfinite_tail_is_not_settled():
    t = np.arange(1001) * DT_S
    y = np.exp(-t)
    y[-5:] = np.nan
    y[-1] = np.inf
    r = response_metrics(t, y)
    assert r["n_nonfinite"] == 5
    assert not r["settled"]
    assert r["settling_time_s"] == pytest.approx(t[-1], abs=1e-12)
    assert r["peak"] == pytest.approx(1.0, rel=1e-12)
    assert math.isfinite(r["rms"])


# ---- voltage metrics -------------------------------------------------------------------


def test_voltage_limit_fractions_on_clipped_ramp():
    n = 401
    t = np.arange(n) * 1e-3
    ramp = np.linspace(-2.0, 2.0, n)  # |ramp| >= 1 on 101 + 101 samples
    v_max = np.array([200.0, 400.0, 100.0])
    # third patch: 3 samples a rounding error (1e-12) below the limit count as at it,
    # the rest sit 1e-6 below it and do not
    near = np.full(n, 100.0 * (1.0 - 1e-6))
    near[[7, 100, 300]] = 100.0 * (1.0 - 1e-12)
    v = np.column_stack([np.clip(200.0 * ramp, -200.0, 200.0), 100.0 * ramp, near])
    m = voltage_metrics(t, v, v_max)
    assert m["peak_v"] == 200.0
    np.testing.assert_allclose(m["limit_fraction_per_patch"], [1.0, 0.5, 1.0], rtol=1e-11)
    assert m["limit_fraction"] == 1.0
    np.testing.assert_array_equal(m["saturated_fraction_per_patch"], [202 / 401, 0.0, 3 / 401])
    assert m["saturated_fraction"] == (202 + 3) / (3 * 401)


def test_voltage_rms_of_sine():
    t = np.linspace(0.0, 1.0, 257)
    v = 150.0 * np.sin(2.0 * math.pi * 3.0 * t)
    m = voltage_metrics(t, v, 300.0)
    assert m["rms_v"] == pytest.approx(150.0 / math.sqrt(2.0), rel=1e-6)
    assert m["limit_fraction"] == pytest.approx(0.5, rel=1e-6)
    assert m["saturated_fraction"] == 0.0


# ---- bad input -------------------------------------------------------------------------


def test_bad_inputs_raise_argument_error(t_s, two_modes):
    with pytest.raises(ArgumentError, match="settle_fraction"):
        response_metrics(t_s, two_modes, settle_fraction=1.5)
    with pytest.raises(ArgumentError, match="'y'"):
        response_metrics(t_s, two_modes[:-1])
    with pytest.raises(ArgumentError, match="v_max_v"):
        voltage_metrics(t_s, two_modes, 0.0)
    with pytest.raises(ArgumentError, match="n_modes"):
        identify_modes_era(t_s, two_modes, 0)
    bad_t = t_s.copy()
    bad_t[10:] += 0.5 * DT_S  # one step 50 % long: not nearly uniform
    with pytest.raises(ArgumentError, match="t_s"):
        identify_modes_era(bad_t, two_modes, 2)
    with pytest.raises(ArgumentError, match="t_start_s"):
        identify_modes_era(t_s, two_modes, 2, t_start_s=T_END_S - 3 * DT_S)
    with pytest.raises(ArgumentError, match="band_rad_s"):
        dominant_mode(t_s, two_modes, band_rad_s=(10.0, 1.0))
