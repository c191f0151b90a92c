"""Tests of the controllers package on a small synthetic 4-mode plant built here.

Plant: unit modal masses, K = diag(omega^2) with omega = [3, 10, 20, 60] rad/s,
stiffness-proportional damping D = 2 zeta K / omega_ref (zeta = 0.01 at omega_ref = 3 rad/s),
Eu a fixed-seed random (4 x np) matrix, tip rows phi_w / phi_theta, collocated sensors
s = Eu^T q. All numbers are test fixtures, not physics of the project.
"""

from __future__ import annotations

import itertools

import control
import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import avc_mj.controllers as ctl

OMEGA = np.array([3.0, 10.0, 20.0, 60.0])
ZETA_REF = 0.01
OMEGA_REF = OMEGA[0]
PHI_W = np.array([2.0, 0.3, -2.0, 0.2])
PHI_THETA = np.array([0.1, 1.4, 0.05, -1.4])
EU_SCALE = 1e-2  # generalized force per volt, keeps LQR poles well below the sample rate
PERIOD_S = 1e-3
N_MODES = 4


def make_plant(n_patches: int = 12, seed: int = 0):
    """Named StateSpace plus (M, K, D, Eu) of the synthetic wing."""
    rng = np.random.default_rng(seed)
    n = N_MODES
    m = np.eye(n)
    k = np.diag(OMEGA**2)
    d = 2.0 * ZETA_REF * k / OMEGA_REF
    eu = EU_SCALE * rng.normal(size=(n, n_patches))
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-k, -d]])
    b_forces = np.hstack([eu, PHI_W[:, None], PHI_THETA[:, None]])
    b = np.vstack([np.zeros((n, n_patches + 2)), b_forces])
    c_q = np.vstack([PHI_W, PHI_THETA, rng.normal(size=(2, n)), eu.T])
    c = np.hstack([c_q, np.zeros_like(c_q)])
    sys = control.ss(
        a,
        b,
        c,
        np.zeros((c.shape[0], b.shape[1])),
        states=[f"q[{i}]" for i in range(n)] + [f"qdot[{i}]" for i in range(n)],
        inputs=[f"V[{i}]" for i in range(n_patches)] + ["F_tip", "T_tip"],
        outputs=["tip_w", "tip_theta", "root_M", "root_T"] + [f"s[{i}]" for i in range(n_patches)],
    )
    return sys, m, k, d, eu


def damping_ratio(lam: np.ndarray) -> np.ndarray:
    return -lam.real / np.abs(lam)


def mode_of_eigs(a: np.ndarray, n_plant_states: int) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of ``a`` and the plant mode dominating each eigenvector (modal energy)."""
    lam, vec = np.linalg.eig(a)
    n = n_plant_states // 2
    q, qdot = vec[:n, :], vec[n:n_plant_states, :]
    energy = np.abs(qdot) ** 2 + (OMEGA[:, None] ** 2) * np.abs(q) ** 2
    return lam, np.argmax(energy, axis=0)


def same_spectrum(a: np.ndarray, b: np.ndarray, rtol: float) -> bool:
    """Every eigenvalue of each set has a partner in the other within rtol * |lambda|."""
    a, b = np.asarray(a), np.asarray(b)
    near = np.abs(a[:, None] - b[None, :]) <= rtol * np.maximum(np.abs(a)[:, None], 1.0)
    return a.size == b.size and bool(near.any(axis=1).all() and near.any(axis=0).all())


V_MAX = np.full(12, 200.0)
OPEN_LOOP_ZETA = ZETA_REF * OMEGA / OMEGA_REF


# ---------------------------------------------------------------- LQR


@pytest.mark.parametrize("rate_weight", [0.0, 0.1])
def test_lqr_gain_matches_independent_care(rate_weight: float) -> None:
    sys, _, _, _, eu = make_plant()
    weights = ctl.LQRWeights(
        tip_w_m=0.01, tip_theta_rad=0.02, voltage_v=100.0, modal_rate_weight=rate_weight
    )
    lqr = ctl.LQR.design(sys, weights=weights, period_s=PERIOD_S, v_max_v=V_MAX)
    # independent cost: Bryson's rule on the tip rows + documented rate term
    cz = np.vstack([PHI_W / 0.01, PHI_THETA / 0.02])
    q = np.zeros((8, 8))
    q[:4, :4] = cz.T @ cz
    q[4:, 4:] = rate_weight * np.linalg.norm(cz.T @ cz, 2) * np.diag(1.0 / OMEGA**2)
    r = np.eye(12) / 100.0**2
    a = np.asarray(sys.A)
    b_v = np.vstack([np.zeros((4, 12)), eu])
    p = scipy.linalg.solve_continuous_are(a, b_v, q, r)
    k_ref = np.linalg.solve(r, b_v.T @ p)
    rel = np.linalg.norm(lqr.K - k_ref) / np.linalg.norm(k_ref)
    print(f"LQR rate_weight={rate_weight}: |K - K_care|/|K| = {rel:.3e}")
    assert rel < 1e-8
    cl = np.linalg.eigvals(a - b_v @ k_ref)
    assert same_spectrum(lqr.closed_loop_eigs, cl, rtol=1e-7)


def test_lqr_closed_loop_stable_and_every_mode_more_damped() -> None:
    sys, _, _, _, _ = make_plant()
    weights = ctl.LQRWeights(tip_w_m=0.01, tip_theta_rad=0.01, voltage_v=100.0)
    lqr = ctl.LQR.design(sys, weights=weights, period_s=PERIOD_S, v_max_v=V_MAX)
    a_cl = np.asarray(sys.A) - np.asarray(sys.B)[:, :12] @ lqr.K
    lam, mode = mode_of_eigs(a_cl, 8)
    zeta = damping_ratio(lam)
    print("LQR closed-loop damping per mode:", [zeta[mode == i].min() for i in range(4)])
    assert np.all(lam.real < 0.0)
    assert sorted(set(mode.tolist())) == [0, 1, 2, 3]
    for i in range(4):
        assert zeta[mode == i].min() > OPEN_LOOP_ZETA[i]
    assert lqr.sampled_spectral_radius < 1.0


def test_lqr_runtime_matches_sampled_recursion() -> None:
    """Calling the controller through ZOH reproduces x_{k+1} = (A_d - B_d K) x_k."""
    sys, _, _, _, _ = make_plant()
    weights = ctl.LQRWeights(tip_w_m=0.01, tip_theta_rad=0.01, voltage_v=100.0)
    v_big = np.full(12, 1e6)  # no clipping in this test
    lqr = ctl.LQR.design(sys, weights=weights, period_s=PERIOD_S, v_max_v=v_big)
    # exact ZOH by the augmented matrix exponential (independent of control.c2d)
    aug = scipy.linalg.expm(
        np.block([[np.asarray(sys.A), np.asarray(sys.B)[:, :12]], [np.zeros((12, 20))]]) * PERIOD_S
    )
    a_d, b_d = aug[:8, :8], aug[:8, 8:]
    x = np.array([0.01, -0.004, 0.002, 0.001, 0.0, 0.03, 0.0, 0.0])
    x_ref = x.copy()
    for k in range(50):
        t = k * PERIOD_S
        u = lqr(t, {"q": x[:4], "qdot": x[4:]})
        # a call between samples holds the command
        assert np.array_equal(lqr(t + 0.5 * PERIOD_S, {"q": x[:4] * 7, "qdot": x[4:]}), u)
        x = a_d @ x + b_d @ u
        x_ref = (a_d - b_d @ lqr.K) @ x_ref
    assert np.linalg.norm(x - x_ref) <= 1e-12 * np.linalg.norm(x_ref) + 1e-15
    assert lqr.last_clip.clipped_calls == 0


def test_lqr_rate_weight_restores_detectability() -> None:
    """An undamped mode invisible at the tip: weight 0 raises, weight > 0 damps it."""
    sys, _, k, _, _ = make_plant()
    a = np.asarray(sys.A).copy()
    a[4:, 4:] = 0.0  # no structural damping at all
    c = np.asarray(sys.C).copy()
    c[:2, 3] = 0.0  # mode 3 has no tip deflection or twist
    undamped = control.ss(
        a,
        sys.B,
        c,
        sys.D,
        states=sys.state_labels,
        inputs=sys.input_labels,
        outputs=sys.output_labels,
    )
    with pytest.raises(ctl.ControllerDesignError, match="invisible"):
        ctl.LQR.design(
            undamped,
            weights=ctl.LQRWeights(0.01, 0.01, 100.0, modal_rate_weight=0.0),
            period_s=PERIOD_S,
            v_max_v=V_MAX,
        )
    lqr = ctl.LQR.design(
        undamped,
        weights=ctl.LQRWeights(0.01, 0.01, 100.0, modal_rate_weight=0.1),
        period_s=PERIOD_S,
        v_max_v=V_MAX,
    )
    assert np.max(lqr.closed_loop_eigs.real) < 0.0
    assert np.max(np.abs(lqr.open_loop_eigs.real)) < 1e-9


# ---------------------------------------------------------------- piezo damping


def test_piezo_damping_square_eu_is_exact() -> None:
    _, m, k, d, eu = make_plant(n_patches=4)
    psi = 1.5
    pd = ctl.PiezoDamping.design(
        eu, d, psi=psi, period_s=PERIOD_S, v_max_v=np.full(4, 200.0), mass=m, stiffness=k
    )
    err = np.abs(eu @ pd.gain - psi * d).max() / np.abs(psi * d).max()
    print(f"square Eu: max|Eu G - psi D|/max|psi D| = {err:.3e}")
    assert err < 1e-10
    assert np.allclose(pd.gain, psi * np.linalg.solve(eu, d), rtol=1e-10, atol=0.0)


def test_piezo_damping_minimum_norm_for_wide_eu() -> None:
    sys, _, _, d, eu = make_plant()
    psi = 2.0
    pd = ctl.PiezoDamping.design(eu, d, psi=psi, period_s=PERIOD_S, v_max_v=V_MAX)
    null = scipy.linalg.null_space(eu)  # (12, 8)
    leak = np.linalg.norm(null.T @ pd.gain) / np.linalg.norm(pd.gain)
    print(f"wide Eu: |null(Eu)^T G|/|G| = {leak:.3e}")
    assert null.shape == (12, 8)
    assert leak < 1e-12
    assert np.abs(eu @ pd.gain - psi * d).max() < 1e-10 * np.abs(psi * d).max()
    # minimum-norm least squares from an independent solver
    g_lstsq = scipy.linalg.lstsq(eu, psi * d, lapack_driver="gelsd")[0]
    assert np.allclose(pd.gain, g_lstsq, rtol=1e-10, atol=1e-12 * np.abs(g_lstsq).max())
    # the StateSpace route (M = I, D taken from A) gives the same gain
    pd_ss = ctl.PiezoDamping.from_state_space(sys, psi=psi, period_s=PERIOD_S, v_max_v=V_MAX)
    assert np.allclose(pd_ss.gain, pd.gain, rtol=1e-12, atol=1e-14)


def test_piezo_damping_multiplies_modal_damping_by_one_plus_psi() -> None:
    _, m, k, d, eu = make_plant()
    psi = 2.0
    pd = ctl.PiezoDamping.design(
        eu, d, psi=psi, period_s=PERIOD_S, v_max_v=V_MAX, mass=m, stiffness=k
    )
    lam, mode = mode_of_eigs(pd.closed_loop_matrix(m, k, d), 8)
    zeta = damping_ratio(lam)
    assert np.all(lam.real < 0.0)
    for i in range(4):
        # decoupled modes: zeta_cl = (1 + psi) zeta_ol exactly (all still underdamped)
        assert np.allclose(zeta[mode == i], (1 + psi) * OPEN_LOOP_ZETA[i], rtol=1e-9)
    assert pd.sampled_spectral_radius < 1.0


def test_max_psi_for_limits_is_tight_on_the_worst_vertex() -> None:
    _, _, _, d, eu = make_plant()
    v_max = np.linspace(100.0, 300.0, 12)
    pd = ctl.PiezoDamping.design(eu, d, psi=1.0, period_s=PERIOD_S, v_max_v=v_max)
    qdot_peak = np.array([0.5, 0.2, 0.1, 0.05])
    psi_max = pd.max_psi_for_limits(qdot_peak)
    worst = np.zeros(12)
    for signs in itertools.product([-1.0, 1.0], repeat=4):
        worst = np.maximum(worst, np.abs(psi_max * pd.unit_gain @ (np.array(signs) * qdot_peak)))
    print(f"psi_max = {psi_max:.6g}, max |V|/V_max over vertices = {np.max(worst / v_max):.15f}")
    assert np.all(worst <= v_max * (1 + 1e-12))
    assert np.isclose(np.max(worst / v_max), 1.0, rtol=1e-12)


# ---------------------------------------------------------------- clipping


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=300, deadline=None)
@given(
    u=hnp.arrays(np.float64, 6, elements=finite_or_not),
    v_max=hnp.arrays(
        np.float64, 6, elements=st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)
    ),
)
def test_clip_holds_for_any_input(u: np.ndarray, v_max: np.ndarray) -> None:
    out, report = ctl.clip_to_limits(u, v_max)
    assert np.all(np.isfinite(out))
    assert np.all(np.abs(out) <= v_max)
    nan = np.isnan(u)
    assert np.array_equal(report.nan, nan)
    assert np.all(out[nan] == 0.0)
    inside = ~nan & (np.abs(u) <= v_max)
    assert np.array_equal(out[inside], u[inside])
    assert np.array_equal(report.clipped, ~inside)
    assert np.all(np.abs(out[~inside & ~nan]) == v_max[~inside & ~nan])
    assert np.all(report.excess_v[~inside & ~nan] > 0.0)
    assert report.clipped_calls == int((~inside).any())


def test_clip_report_counts_clipped_calls_in_a_controller() -> None:
    _, _, _, d, eu = make_plant()
    pd = ctl.PiezoDamping.design(eu, d, psi=1.0, period_s=PERIOD_S, v_max_v=np.full(12, 1.0))
    assert isinstance(pd, ctl.Controller)
    calls = [np.full(4, 1e9), np.zeros(4), np.array([np.nan, 0, 0, 0]), np.full(4, 1e300)]
    for k, qdot in enumerate(calls):
        out = pd(k * PERIOD_S, {"qdot": qdot})
        assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= 1.0)
        if k == 2:
            assert pd.last_clip.nan.all() and np.all(out == 0.0)
    assert pd.last_clip.clipped_calls == 3
    assert pd.last_clip.clipped.all()
    pd.reset()
    assert pd.last_clip.clipped_calls == 0


# ---------------------------------------------------------------- PPF


def test_ppf_single_mode_condition_is_the_true_boundary() -> None:
    sys, _, _, _, _ = make_plant()
    omega_f = 0.8 * OMEGA[0]
    zeta_f = 0.3
    limit = OMEGA[0] ** 2 * omega_f**2  # unit modal mass, b = e = 1 with the default maps
    kwargs = dict(target_modes=[0], zeta_f=zeta_f, omega_f_rad_s=omega_f)
    below = ctl.PPF.design(sys, gains=0.99 * limit, period_s=PERIOD_S, v_max_v=V_MAX, **kwargs)
    assert np.isclose(below.gain_limits[0], limit, rtol=1e-12)
    with pytest.raises(ctl.ControllerDesignError, match="gains"):
        ctl.PPF.design(sys, gains=1.01 * limit, period_s=PERIOD_S, v_max_v=V_MAX, **kwargs)
    # independent: roots of (s^2 + 2 zeta w s + w^2)(s^2 + 2 zeta_f w_f s + w_f^2) - g
    structure = [1.0, 2 * OPEN_LOOP_ZETA[0] * OMEGA[0], OMEGA[0] ** 2]
    filt = [1.0, 2 * zeta_f * omega_f, omega_f**2]
    for factor, stable in [(0.99, True), (1.01, False)]:
        poly = np.polysub(np.polymul(structure, filt), [factor * limit])
        roots = np.roots(poly)
        assert bool(np.all(roots.real < 0.0)) is stable
        if stable:  # the design's loop = mode 0 + filter (roots) and modes 1-3 unchanged
            others = np.linalg.eigvals(np.asarray(sys.A))
            others = others[np.abs(np.abs(others) - OMEGA[0]) > 1e-6]
            expected = np.concatenate([roots, others])
            assert same_spectrum(below.closed_loop_eigs, expected, rtol=1e-8)


def test_ppf_general_check_catches_what_the_static_condition_cannot() -> None:
    """Reversed actuator map: b*e < 0, no static bound, but the loop is unstable."""
    sys, _, _, _, _ = make_plant()
    parts = ctl.parse_modal_plant(sys)
    g_map = -scipy.linalg.pinv(parts.B_v[4:, :])[:, [0]]
    # independent: (s^2 + 2 zeta w s + w^2)(s^2 + 2 zeta_f w s + w^2) + g has Re > 0 roots
    poly = np.polyadd(
        np.polymul([1.0, 2 * OPEN_LOOP_ZETA[0] * 3.0, 9.0], [1.0, 2 * 0.3 * 3.0, 9.0]), [10.0]
    )
    assert np.max(np.roots(poly).real) > 0.0
    with pytest.raises(ctl.ControllerDesignError, match="max Re"):
        ctl.PPF.design(
            sys,
            target_modes=[0],
            gains=10.0,
            zeta_f=0.3,
            period_s=PERIOD_S,
            v_max_v=V_MAX,
            g_map=g_map,
        )


def test_ppf_damps_targeted_modes_and_leaves_others() -> None:
    sys, _, _, _, _ = make_plant()
    targets = [0, 1]
    gains = 0.5 * OMEGA[targets] ** 4  # half the classical limit w^2 * w_f^2 with w_f = w
    ppf = ctl.PPF.design(
        sys, target_modes=targets, gains=gains, zeta_f=0.3, period_s=PERIOD_S, v_max_v=V_MAX
    )
    n_f = 2 * len(targets)
    parts = ctl.parse_modal_plant(sys)
    c_s, _ = parts.sensors()
    a_f, b_f, c_f = ctl.ppf.filter_bank(ppf.omega_f_rad_s, ppf.zeta_f, ppf.gains)
    a_cl = np.block(
        [
            [parts.A, parts.B_v @ ppf.g_map @ c_f],
            [b_f @ np.eye(4)[targets] @ ppf.sensor_to_mode @ c_s, a_f],
        ]
    )
    assert a_cl.shape == (8 + n_f, 8 + n_f)
    lam, mode = mode_of_eigs(a_cl, 8)
    zeta = damping_ratio(lam)
    assert np.all(lam.real < 0.0)
    for i in range(4):
        z_i = zeta[mode == i]
        print(f"PPF mode {i}: open {OPEN_LOOP_ZETA[i]:.4f}, closed {np.round(z_i, 4)}")
        if i in targets:
            assert z_i.size == 4 and z_i.min() > OPEN_LOOP_ZETA[i]
        else:
            assert np.allclose(z_i, OPEN_LOOP_ZETA[i], rtol=1e-9)
    assert ppf.sampled_spectral_radius < 1.0


def test_ppf_runtime_matches_sampled_recursion() -> None:
    """The controller's discrete filters reproduce the analysed sampled closed loop."""
    sys, _, _, _, _ = make_plant()
    ppf = ctl.PPF.design(
        sys,
        target_modes=[0],
        gains=0.5 * OMEGA[0] ** 4,
        zeta_f=0.3,
        period_s=PERIOD_S,
        v_max_v=np.full(12, 1e6),
    )
    parts = ctl.parse_modal_plant(sys)
    c_s, _ = parts.sensors()
    sys_d = control.c2d(control.ss(parts.A, parts.B_v, c_s, 0.0), PERIOD_S, "zoh")
    x = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    z = np.zeros(2)
    xz_ref = np.concatenate([x, z])
    a_cl_d = np.block(
        [
            [sys_d.A, sys_d.B @ ppf.g_map @ ppf.C_f],
            [ppf.B_fd @ (ppf.sensor_to_mode @ c_s)[[0]], ppf.A_fd],
        ]
    )
    for k in range(200):
        u = ppf(k * PERIOD_S, {"sensor": c_s @ x})
        x = sys_d.A @ x + sys_d.B @ u
        xz_ref = a_cl_d @ xz_ref
    assert np.linalg.norm(x - xz_ref[:8]) <= 1e-10 * np.linalg.norm(xz_ref[:8])


# ---------------------------------------------------------------- estimators


def test_kalman_converges_on_noise_free_trajectory() -> None:
    sys, _, _, _, _ = make_plant()
    period = 1e-2
    n_steps = 400
    parts = ctl.parse_modal_plant(sys)
    c_s, d_s = parts.sensors()
    rng = np.random.default_rng(1)
    u = rng.uniform(-50.0, 50.0, size=(n_steps, 12))
    x0 = np.array([0.01, -0.005, 0.002, 0.001, 0.0, 0.05, 0.0, 0.0])
    t = np.arange(n_steps) * period
    # independent exact ZOH simulation (scipy.signal.lsim, interp=False)
    _, y, x = scipy.signal.lsim((parts.A, parts.B_v, c_s, d_s), u, t, X0=x0, interp=False)
    kf = ctl.KalmanEstimator(
        sys, period_s=period, process_noise_intensity=1.0, sensor_noise_intensity=1e-8
    )
    assert np.allclose(kf.L_predict, kf.A_d @ kf.L_current, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(kf.estimator_eigs)) < 1.0
    u_prev = np.zeros(12)
    for k in range(n_steps):
        x_hat = kf.update(y[k], u_prev)
        u_prev = u[k]
    rel = np.linalg.norm(x_hat - x[-1]) / np.linalg.norm(x[-1])
    print(f"Kalman relative error after {n_steps} steps: {rel:.3e}")
    assert rel < 1e-3


def test_lqr_with_kalman_uses_sensor_signals() -> None:
    sys, _, _, _, _ = make_plant()
    weights = ctl.LQRWeights(tip_w_m=0.01, tip_theta_rad=0.01, voltage_v=100.0)
    noise = ctl.KalmanNoise(process_noise_intensity=1.0, sensor_noise_intensity=1e-8)
    lqr = ctl.LQR.design(
        sys,
        weights=weights,
        period_s=PERIOD_S,
        v_max_v=np.full(12, 1e6),
        estimator="kalman",
        kalman_noise=noise,
    )
    parts = ctl.parse_modal_plant(sys)
    c_s, _ = parts.sensors()
    kf = lqr.kalman
    x0 = np.array([0.01, -0.005, 0.002, 0.001, 0.0, 0.05, 0.0, 0.0])
    x = x0.copy()
    for k in range(3000):
        u = lqr(k * PERIOD_S, {"sensor": c_s @ x})
        assert np.allclose(u, -lqr.K @ kf.estimate, rtol=1e-12, atol=1e-300)
        x = kf.A_d @ x + kf.B_d @ u
    # separation principle: the loop decays like its slowest pole, |A_d - L C| and
    # |A_d - B_d K| both < 1; 3000 steps bring the state far below 1e-3 of its start
    decay = np.linalg.norm(x) / np.linalg.norm(x0)
    print(f"LQR+Kalman: |x_3000|/|x_0| = {decay:.3e}")
    assert decay < 1e-3


def test_bad_inputs_raise_named_errors() -> None:
    sys, _, _, d, eu = make_plant()
    renamed = control.ss(sys.A, sys.B, sys.C, sys.D, states=[f"x{i}" for i in range(8)])
    weights = ctl.LQRWeights(tip_w_m=0.01, tip_theta_rad=0.01, voltage_v=100.0)
    with pytest.raises(ctl.ControllerDesignError, match="plant states"):
        ctl.LQR.design(renamed, weights=weights, period_s=PERIOD_S, v_max_v=V_MAX)
    with pytest.raises(ctl.ControllerDesignError, match="v_max_v"):
        ctl.clip_to_limits(np.zeros(2), np.array([1.0, -1.0]))
    with pytest.raises(ctl.ControllerDesignError, match="period_s"):
        ctl.LQR.design(sys, weights=weights, period_s=0.0, v_max_v=V_MAX)
    pd = ctl.PiezoDamping.design(eu, d, psi=1.0, period_s=PERIOD_S, v_max_v=V_MAX)
    with pytest.raises(ctl.MeasurementError, match="qdot"):
        pd(0.0, {"q": np.zeros(4)})
    err = ctl.ControllerDesignError("psi", -1.0, "a finite value >= 0")
    assert isinstance(err, ValueError) and err.file == "<arguments>"


def test_rate_feedback_is_passive_and_adds_damping():
    """Collocated V = −g ṡ on M q̈ + D q̇ + K q = Eu V with ṡ = (Eu/g_k)ᵀ q̇ gives the closed
    loop damping D + g Eu diag(1/g_k) Euᵀ ⪰ D: every eigenvalue stays in the left half-plane
    and the damping grows with g (checked on a 4-mode, 3-patch plant)."""
    import scipy.linalg

    from avc_mj.controllers.rate_feedback import RateFeedback

    rng = np.random.default_rng(5)
    omega = np.array([3.0, 10.0, 20.0, 60.0])
    K = np.diag(omega**2)  # unit modal masses
    D = 2 * 0.01 / omega[0] * K
    Eu = rng.normal(size=(4, 3)) * 1e-2
    gear = np.linalg.norm(Eu, axis=0)
    S = (Eu / gear).T  # sensor rows

    def zetas(g):
        Dc = D + g * Eu @ S
        A = np.block([[np.zeros((4, 4)), np.eye(4)], [-K, -Dc]])
        lam = scipy.linalg.eigvals(A)
        return lam, np.sort(-lam.real / np.abs(lam))

    lam0, z0 = zetas(0.0)
    for g in (10.0, 100.0, 1000.0):
        lam, z = zetas(g)
        assert np.all(lam.real < 0)
        assert np.all(z >= z0 - 1e-12)
    c = RateFeedback(50.0, 0.01, np.full(3, 100.0))
    u = c(0.0, {"sensor_rate": np.array([1.0, -3.0, 0.5])})
    assert np.allclose(u, [-50.0, 100.0, -25.0])  # clipped to ±100 V
