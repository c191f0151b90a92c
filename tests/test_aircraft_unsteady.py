"""The aircraft's unsteady strip theory (issue 10): lag states in MuJoCo's ``act`` and in the
modal aircraft's augmented state space; the steady limit, the fast-lag limit, MuJoCo's
linearisation against the modal one, and the Wagner function of a held section."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from conftest import REPO

from avc_mj.analysis.aircraft_compare import FLIGHT_MODES, flight_mode, modal_result, mujoco_result
from avc_mj.config.aircraft import load_aircraft
from avc_mj.mj.aircraft import build_aircraft
from avc_mj.mj.aircraft_aero import AircraftAero
from avc_mj.mj.aircraft_trim import linearize, trim
from avc_mj.mj.callbacks import installed
from avc_mj.mj.unsteady import LAG_RATE_DT
from avc_mj.modal.aircraft import AircraftModal
from avc_mj.physics.theodorsen import JONES_WAGNER, wagner_approx
from avc_mj.physics.unsteady import AngleLag

UAV = REPO / "scenarios" / "aircraft" / "thesis_uav.toml"
HALE = REPO / "scenarios" / "aircraft" / "patil_hale.toml"


@pytest.fixture(scope="module")
def uav():
    return load_aircraft(UAV).with_model(segments=8)


def test_angle_lag_is_the_wing_model_divided_by_v() -> None:
    """AngleLag on α = Q/V gives the wing's UnsteadyStripModel lag law with its states / V:
    same derivatives (to round-off) and, at rest, α_eff = α + α_g exactly."""
    lag = AngleLag.of()
    rng = np.random.default_rng(0)
    a, g = rng.normal(size=5) * 0.1, rng.normal(size=5) * 0.05
    x = lag.steady_states(a, g)
    eff, rates = lag.evaluate(a, g, x, 50.0)
    np.testing.assert_allclose(eff, a + g, rtol=1e-14, atol=1e-16)
    assert np.abs(rates).max() < 1e-12
    # away from rest: x' = (V/b)(α − β x), the wing's law with Q = V α, x_wing = V x
    x = rng.normal(size=(lag.n_terms, 5))
    _, rates = lag.evaluate(a, g, x, 50.0)
    beta = np.r_[lag.lag_rate, lag.gust_rate][:, None]
    drive = np.vstack([np.tile(a, (lag.n_lag, 1)), np.tile(g, (lag.n_gust, 1))])
    np.testing.assert_allclose(rates, 50.0 * (drive - beta * x), rtol=1e-14)


def test_trim_with_steady_lag_states_is_the_quasi_steady_trim(uav) -> None:
    """Both models: the unsteady trim (lag states at their steady values) equals the
    quasi-steady trim (measured: modal 3e-15, MuJoCo 2e-12 relative, the apparent-mass
    tendons' centripetal bias m V² / FAR_SITE_M; tolerance 1e-9, the Newton iteration's
    last step, and 1e-9 rad)."""
    qs = trim(build_aircraft(uav))
    ac = build_aircraft(uav, unsteady=True)
    un = trim(ac)
    assert un.converged and un.act.size == ac.model.na > 0
    for key in ("pitch_rad", "elevator_rad", "thrust_n"):
        assert getattr(un, key) == pytest.approx(getattr(qs, key), rel=1e-9)
    np.testing.assert_allclose(un.qpos, qs.qpos, atol=1e-9)
    mo_qs, mo_un = AircraftModal(uav), AircraftModal(uav, unsteady=True)
    a, b = mo_qs.trim(), mo_un.trim()
    for key in ("pitch_rad", "elevator_rad", "thrust_n"):
        assert getattr(b, key) == pytest.approx(getattr(a, key), rel=1e-9)
    np.testing.assert_allclose(b.q, a.q, atol=1e-9)
    assert b.lag.shape == (4, mo_un.n_strips)


def test_held_at_trim_stays_there(uav) -> None:
    """A trimmed unsteady aircraft whose lag states start at their steady values stays at
    trim: act_dot ≈ 0 at the start, and after 0.05 s (500 steps) of mj_step the lag states
    and hinge angles have moved by less than 1e-7 of their size (the trim residual is 1e-8
    of the weight; the open loop has no unstable mode, only neutral flight roots)."""
    ac = build_aircraft(uav, unsteady=True)
    tr = trim(ac)
    m = ac.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:], d.act[:] = tr.qpos, tr.qvel, tr.ctrl, tr.act
    cb = AircraftAero(ac)
    with installed(cb):
        mujoco.mj_forward(m, d)
        # scale of act_dot: (fastest lag rate) × (largest state); at rest it is round-off
        scale = m.opt.timestep**-1 * LAG_RATE_DT * np.abs(tr.act).max()
        assert np.abs(d.act_dot).max() < 1e-12 * scale  # measured 4e-18
        steps = round(0.05 / m.opt.timestep)
        for _ in range(steps):
            mujoco.mj_step(m, d)
    wing_q = [m.jnt_qposadr[m.dof_jntid[i]] for i in ac.wing_dofs]
    assert np.abs(d.act - tr.act).max() < 1e-7 * np.abs(tr.act).max()
    assert np.abs(d.qpos[wing_q] - tr.qpos[wing_q]).max() < 1e-7 * np.abs(tr.qpos[wing_q]).max()


def test_fast_lag_limit_gives_the_quasi_steady_eigenvalues(uav) -> None:
    """Modal aircraft, circulation lag alone (no non-circulatory terms, which the
    quasi-steady strips do not have): with every lag rate scaled by 1e5 (the lag states
    follow α at once) the unsteady model's mechanical eigenvalues are the quasi-steady ones: every
    quasi-steady eigenvalue below 60 rad/s has an unsteady one within 1e-3 of its size
    (the lag error is O(|λ| / (β V/b)) ≈ 1e-4 here)."""
    qs = AircraftModal(uav)
    un = AircraftModal(uav, unsteady=True, noncirculatory=False)
    lag = un.lag
    un.lag = replace(lag, lag_rate=1e5 * lag.lag_rate, gust_rate=1e5 * lag.gust_rate)
    lam_qs = np.linalg.eigvals(qs.linearize(qs.trim()).A)
    lam_un = np.linalg.eigvals(un.linearize(un.trim()).A)
    for z in lam_qs[(np.abs(lam_qs) < 60.0) & (np.abs(lam_qs) > 1e-3)]:
        assert np.min(np.abs(lam_un - z)) < 1e-3 * abs(z), z


def _continued(modes: list[dict], sys, labels=FLIGHT_MODES) -> dict[str, complex]:  # noqa: ANN001
    """The eigenvalue of ``sys`` nearest each labelled mode of ``modes``."""
    lam = np.linalg.eigvals(sys.A)
    out = {}
    for label in labels:
        e = flight_mode(modes, label)
        z = complex(e["real"], e["imag"])
        out[label] = lam[np.argmin(np.abs(lam - z))]
    return out


def test_rigid_flight_modes_mujoco_vs_modal(uav) -> None:
    """Rigid wings, unsteady: each flight mode (followed from its quasi-steady eigenvalue
    to the nearest unsteady one) of MuJoCo's linearisation (mjd_transitionFD with the lag
    states as activations) and of the modal aircraft's augmented state space agree within
    1 % (quasi-steady: 0.4 %; the strips differ, 8 segments vs 64 strips a wing), and the
    lag moves the short period by more than 10 % (so the check sees the lag)."""
    qa = mujoco_result(uav, rigid=True)
    a = mujoco_result(uav, rigid=True, unsteady=True)
    b = modal_result(uav, rigid=True, unsteady=True)
    za, zb = _continued(qa.modes, a.system), _continued(qa.modes, b.system)
    for label in FLIGHT_MODES:
        assert abs(za[label] - zb[label]) / abs(zb[label]) < 0.01, (label, za, zb)
    sp = flight_mode(qa.modes, "short period")
    z_qs = complex(sp["real"], sp["imag"])
    assert abs(za["short period"] - z_qs) / abs(z_qs) > 0.1


def test_flexible_modes_mujoco_vs_modal_at_light_load() -> None:
    """Flexible HALE at 2 % of the load (ρ and g scaled: small deflection, where the linear
    modal model holds, test_aircraft_flight), unsteady: the first symmetric and
    antisymmetric flap modes, the phugoid and the dutch roll (followed from MuJoCo's
    quasi-steady labelled modes) of the two linearisations agree within 3 % (measured:
    phugoid 1.4 %, dutch roll 0.03 %, flap modes 0.7 and 0.8 %: hinge chain of 16
    segments vs 6 + 4 + 4 modes)."""
    hale = load_aircraft(HALE).with_model(segments=16)
    light = hale.with_flight(
        rho_kg_m3=0.02 * hale.flight.rho_kg_m3, gravity_m_s2=0.02 * hale.flight.gravity_m_s2
    )
    qa = mujoco_result(light, rigid=False)
    a = mujoco_result(light, rigid=False, unsteady=True)
    b = modal_result(light, rigid=False, unsteady=True)
    labels = ("phugoid", "dutch roll", "symmetric flap 1", "antisymmetric flap 1")
    za, zb = _continued(qa.modes, a.system, labels), _continued(qa.modes, b.system, labels)
    for label in labels:
        assert abs(za[label] - zb[label]) / abs(zb[label]) < 0.03, (label, za, zb)


def test_held_section_lift_follows_wagner(uav) -> None:
    """Rigid aircraft, no gravity, made 1e6 times heavier (it does not respond in 0.2 s),
    flying at V with a pitch step α at t = 0 and the lag states at rest for α = 0: every
    wing strip's lift over its steady (quasi-steady) value follows R.T. Jones's Wagner
    function φ(s) = 1 − Σ A_i e^{−β_i s}, s = V t / b, within 2e-3 (explicit Euler of the
    lag states at (rate × dt) ≤ 0.01 gives a relative error of the transient below that)."""
    ac = build_aircraft(uav, rigid=True, gravity=False, unsteady=True)
    m = ac.model
    m.body_mass[:] *= 1e6
    m.body_inertia[:] *= 1e6
    qs_ac = build_aircraft(uav, rigid=True, gravity=False)
    qs_ac.model.body_mass[:] *= 1e6
    qs_ac.model.body_inertia[:] *= 1e6
    alpha, V = 0.05, uav.flight.speed_m_s
    quat = np.array([np.cos(alpha / 2), 0.0, -np.sin(alpha / 2), 0.0])
    cb, cq = AircraftAero(ac), AircraftAero(qs_ac)
    d, dq = mujoco.MjData(m), mujoco.MjData(qs_ac.model)
    for dd in (d, dq):
        dd.qpos[3:7] = quat
        dd.qvel[0] = V
    wing = np.arange(2 * (uav.model.segments + 1))
    b = 0.5 * cb.table.chord_m[wing]
    with installed(cq):
        mujoco.mj_forward(qs_ac.model, dq)
        f_qs = cq.last_force_n[wing].copy()
    lift_dir = np.array([0.0, 0.0, 1.0])  # normal to the relative wind (world −x)
    errs = []
    with installed(cb):
        for _ in range(round(0.2 / m.opt.timestep)):
            mujoco.mj_forward(m, d)
            s = V * d.time / b
            ratio = (cb.last_force_n[wing] @ lift_dir) / (f_qs @ lift_dir)
            errs.append(np.abs(ratio - wagner_approx(s, JONES_WAGNER)).max())
            mujoco.mj_step(m, d)
    assert max(errs) < 2e-3


def test_apparent_mass_mujoco_vs_modal_vs_closed_form() -> None:
    """The rigid-body block of the apparent mass (MuJoCo: mass matrix with minus without
    the spatial tendons' armature; modal: ``M_added``): heave = π ρ (b_w² 2L + b_h² s_h)
    (the wings and the horizontal tail, closed form) to 1e-12; every entry MuJoCo vs modal
    within 1e-12 of the largest, except roll inertia Σ m y² (segment midpoints vs 64
    strips: midpoint rule, measured 0.09 %) within 0.5 %; nothing along body x (no
    chordwise apparent mass)."""
    cfg = load_aircraft(UAV).with_model(segments=16)

    def full_mass(ac) -> np.ndarray:  # noqa: ANN001
        d = mujoco.MjData(ac.model)
        mujoco.mj_forward(ac.model, d)
        out = np.zeros((ac.model.nv, ac.model.nv))
        mujoco.mj_fullM(ac.model, d, out)
        return out

    dm = (full_mass(build_aircraft(cfg, unsteady=True)) - full_mass(build_aircraft(cfg)))[:6, :6]
    mo = AircraftModal(cfg, unsteady=True).M_added[:6, :6]
    rho, c = cfg.flight.rho_kg_m3, cfg.wing.structure.sections[0].chord_m
    ht = cfg.horizontal_tail
    heave = np.pi * rho * (0.25 * c**2 * 2 * cfg.wing.span_m + 0.25 * ht.chord_m**2 * ht.extent_m)
    assert dm[2, 2] == pytest.approx(heave, rel=1e-12)
    assert mo[2, 2] == pytest.approx(heave, rel=1e-12)
    assert np.abs(dm[0]).max() < 1e-12 and np.abs(mo[0]).max() < 1e-12
    assert dm[3, 3] == pytest.approx(mo[3, 3], rel=0.005)
    off = np.ones((6, 6), dtype=bool)
    off[3, 3] = False
    assert np.abs(dm - mo)[off].max() < 1e-12 * np.abs(mo).max()


def test_gust_input_drives_the_kussner_states_only(uav) -> None:
    """The linear models' w_gust column (rigid aircraft, so every strip's normal is the
    body's): on each Küssner row ∂x_g'/∂w = (V/b)(∂α_g/∂w) = (V/b)(1/V) = 1/b exactly
    (closed form: ∂α/∂w = (u_c n_z − u_n x_z)/V² = 1/V in level flight on the horizontal
    strips, 0 on the vertical tail, whose normal is along y); zero on the Wagner
    rows (the motion's angle does not see the wind). MuJoCo (mjd_transitionFD) within 1e-6
    relative (its finite-difference step), modal within 1e-6."""
    ac = build_aircraft(uav, rigid=True, unsteady=True)
    mj = linearize(ac, trim(ac))
    mo = AircraftModal(uav, rigid=True, unsteady=True)
    lin_mo = mo.linearize(mo.trim())
    t_mj = AircraftAero(ac).table
    tables = [mo.wing_tables[1], mo.wing_tables[-1], mo.tails]
    # per strip: 1/b on the horizontal strips, 0 on the vertical tail (normal along y)
    g_mj = t_mj.normal_axis[:, 2] / (0.5 * t_mj.chord_m)
    g_mo = np.concatenate([t.normal_axis[:, 2] / (0.5 * t.chord_m) for t in tables])
    for sys, expected in ((mj, g_mj), (lin_mo, g_mo)):
        names = list(sys.state_labels)
        col = sys.B[:, list(sys.input_labels).index("w_gust")]
        for tag in ("x_g1", "x_g2"):
            rows = [i for i, n in enumerate(names) if n.startswith(tag + "[")]
            np.testing.assert_allclose(col[rows], expected, rtol=1e-6, atol=1e-9)
        for tag in ("x_w1", "x_w2"):
            rows = [i for i, n in enumerate(names) if n.startswith(tag + "[")]
            assert np.abs(col[rows]).max() < 1e-6 * expected.max()
