"""Linearisation, joint modes, modal projection, and the time-step / integrator choice."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
import scipy.linalg
from conftest import WINGS, uniform_wing_dict

from avc_mj.bridge.projection import hinge_matrix, mac, project_on_modal
from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.mj.build import build_wing
from avc_mj.mj.integrator import (
    choose_timestep,
    discrete_map,
    mode_damping,
    nice_floor,
    omega_max_rad_s,
    stability_limit_s,
    stiffness_and_mass,
)
from avc_mj.mj.linearize import joint_modes, linearize
from avc_mj.modal.model import ModalModel


@pytest.fixture(scope="module")
def uav16():
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    return wing, build_wing(wing, 16)


def _undamped(wing):
    return replace(wing, structure=replace(wing.structure, damping_ratio=0.0))


def test_eigenvalues_match_joint_modes(uav16):
    """Damping (2ζ/ω_ref)K per uncoupled flap/twist block keeps |λ| = ω exactly; the
    exact Euler-map inversion leaves only finite-difference round-off (measured ~1e-10)."""
    _, wm = uav16
    sys = linearize(wm)
    omega, _ = joint_modes(wm)
    lam = np.linalg.eigvals(sys.A)
    err = [np.min(np.abs(np.abs(lam) - w)) / w for w in omega[:5]]
    print("\n|λ| vs ω, relative:", np.array(err))
    assert max(err) < 1e-4


def test_patch_columns_of_b_are_gear_times_tendon_coefficients(uav16):
    """B velocity rows = M⁻¹ (gear · coef) with coef read back from the compiled tendon."""
    _, wm = uav16
    m = wm.model
    sys = linearize(wm)
    _, M = stiffness_and_mass(m)
    nv = m.nv
    assert np.abs(sys.B[:nv]).max() == 0.0
    for k, a in enumerate(wm.patch_actuator_ids):
        tendon = m.actuator_trnid[a, 0]
        q = np.zeros(nv)
        for w in range(m.tendon_adr[tendon], m.tendon_adr[tendon] + m.tendon_num[tendon]):
            q[m.jnt_dofadr[m.wrap_objid[w]]] += m.actuator_gear[a, 0] * m.wrap_prm[w]
        expected = np.linalg.solve(M, q)
        assert np.allclose(sys.B[nv:, k], expected, rtol=0, atol=1e-8 * np.abs(expected).max())


def test_static_gains_equal_the_joint_stiffness_solve(uav16):
    """−C A⁻¹ B for F_tip → tip_w and T_tip → tip_theta against J K⁻¹ Jᵀ (tip site)."""
    _, wm = uav16
    m, d = wm.model, mujoco.MjData(wm.model)
    sys = linearize(wm)
    gain = -sys.C @ np.linalg.solve(sys.A, sys.B)
    K, _ = stiffness_and_mass(m)
    mujoco.mj_forward(m, d)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, wm.tip_site_id)
    w_exact = jp[2] @ np.linalg.solve(K, jp[2])
    twist_row = -jr[1]  # rotation about −y (leading edge up)
    th_exact = twist_row @ np.linalg.solve(K, twist_row)
    i_w, i_th = sys.output_index["tip_w"], sys.output_index["tip_theta"]
    i_f, i_t = sys.input_index["F_tip"], sys.input_index["T_tip"]
    print(f"\nstatic tip_w/F = {gain[i_w, i_f]:.10g} vs {w_exact:.10g}")
    assert gain[i_w, i_f] == pytest.approx(w_exact, rel=1e-6)
    assert gain[i_th, i_t] == pytest.approx(th_exact, rel=1e-6)


def test_signal_names_match_the_modal_state_space(uav16):
    wing, wm = uav16
    sys = linearize(wm)
    modal_ss = ModalModel(wing).state_space()
    assert sys.input_labels == modal_ss.input_labels
    assert sys.output_labels == modal_ss.output_labels
    assert sys.state_labels[0] == "qpos[flap1]" and sys.state_labels[-1] == "qvel[twist16]"
    assert sys.nstates == 2 * wm.model.nv


def test_frequencies_and_shapes_match_the_modal_model():
    """Patched wing, N = 32: frequencies within the 0.5 % discretisation target of a
    converged modal model (40 + 40 modes; with 10 + 10 the Ritz model is itself ~0.5 %
    high, the 24 patch edges being stiffness jumps); MAC > 0.999 of the joint modes
    projected on 10 + 10 modes."""
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    wm = build_wing(wing, 32)
    omega, vec = joint_modes(wm)
    converged = ModalModel(wing, 40, 40)
    ref = np.array([x.omega_rad_s for x in converged.modes[:5]])
    err = omega[:5] / ref - 1
    print("\nMuJoCo N=32 vs modal 40+40, %:", np.round(100 * err, 4))
    assert np.all(np.abs(err) < 0.005)
    modal = ModalModel(wing, 10, 10)
    q = project_on_modal(wm, modal, vec[:, :5])
    modal_vec = np.array([x.vector for x in modal.modes[:5]]).T
    diag = np.diag(mac(q, modal_vec, modal.M))
    print("MAC:", np.round(diag, 6))
    assert np.all(diag > 0.999)


def test_projection_recovers_modal_coordinates_exactly(uav16):
    wing, wm = uav16
    modal = ModalModel(wing, 4, 4)
    H = hinge_matrix(wm, modal)
    q0 = np.random.default_rng(3).normal(size=(modal.n, 3))
    assert np.allclose(project_on_modal(wm, modal, H @ q0), q0, rtol=0, atol=1e-10)
    assert np.allclose(np.diag(mac(q0, q0)), 1.0, rtol=1e-14)


def test_logm_method_within_its_first_order_error(uav16):
    """The generic logm/ZOH conversion of the Euler map errs by O(c h) on a mode with
    damping rate c = ζω: tolerance max ζ_n ω_n h over the first five modes."""
    _, wm = uav16
    h = 0.05 / omega_max_rad_s(wm.model)
    lam = np.linalg.eigvals(linearize(wm, dt_s=h, method="logm").A)
    exact = np.linalg.eigvals(linearize(wm).A)
    exact = sorted(exact[exact.imag > 0], key=abs)[:5]
    err = [np.min(np.abs(lam - x)) / abs(x) for x in exact]
    bound = max(-x.real * h for x in exact)
    print(f"\nlogm error {max(err):.2e}, bound {bound:.2e}")
    assert max(err) < bound


def test_passive_callback_is_part_of_the_linearisation(uav16):
    """A callback adding −k q − c q̇ on the twist hinges shifts A by exactly that."""
    _, wm = uav16
    m = wm.model
    k_extra, c_extra = 123.0, 4.5
    tw = wm.twist_dof_adr

    def callback(model, data):
        if model._address == m._address:
            data.qfrc_passive[tw] -= k_extra * data.qpos[tw] + c_extra * data.qvel[tw]

    base = linearize(wm).A
    assert mujoco.get_mjcb_passive() is None
    mujoco.set_mjcb_passive(callback)
    try:
        with_cb = linearize(wm).A
    finally:
        mujoco.set_mjcb_passive(None)
    _, M = stiffness_and_mass(m)
    nv = m.nv
    sel = np.zeros((nv, nv))
    sel[tw, tw] = 1.0
    expected = np.zeros((2 * nv, 2 * nv))
    expected[nv:, :nv] = -np.linalg.solve(M, k_extra * sel)
    expected[nv:, nv:] = -np.linalg.solve(M, c_extra * sel)
    assert np.abs(with_cb - base - expected).max() < 1e-6 * np.abs(expected).max()


def test_euler_stability_limit_is_two_over_omega_max():
    """Spectral radius of MuJoCo's own Euler map just below and above 2/ω_max."""
    wm = build_wing(_undamped(wing_from_dict(uniform_wing_dict())), 8)
    limit = stability_limit_s(wm.model, "euler")
    assert limit == pytest.approx(2.0 / omega_max_rad_s(wm.model), rel=1e-12)
    rho_below = np.abs(np.linalg.eigvals(discrete_map(wm.model, "euler", 0.99 * limit))).max()
    rho_above = np.abs(np.linalg.eigvals(discrete_map(wm.model, "euler", 1.01 * limit))).max()
    assert rho_below < 1.0 + 1e-8
    assert rho_above > 1.1


def test_rk4_limit_holds_in_a_real_rk4_simulation():
    """With damping the RK4 limit is set by overdamped modes (far below 2√2/ω_max);
    mj_step with RK4 stays bounded at 0.95 of it and diverges at 1.05."""
    wm = build_wing(wing_from_dict(uniform_wing_dict()), 8)
    m = wm.model
    limit = stability_limit_s(m, "rk4")
    assert limit < 0.5 * 2 * np.sqrt(2) / omega_max_rad_s(m)
    peaks = []
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    for f in (0.95, 1.05):
        m.opt.timestep = f * limit
        d = mujoco.MjData(m)
        d.qpos[:] = 1e-6 * np.random.default_rng(0).normal(size=m.nq)
        peak = 0.0
        for _ in range(3000):
            mujoco.mj_step(m, d)
            peak = max(peak, np.abs(d.qpos).max())
            if peak > 1e-2 or d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                peak = np.inf
                break
        peaks.append(peak)
    assert peaks[0] < 1e-5 and peaks[1] == np.inf


def test_choose_timestep_auto_file_settings_and_errors():
    d = uniform_wing_dict()
    wm = build_wing(wing_from_dict(d), 8)
    name, dt, w_max = choose_timestep(wm)
    assert name == "euler" and dt == nice_floor(0.8 * 2.0 / w_max)
    assert wm.model.opt.timestep == dt
    assert choose_timestep(wm.model, "rk4")[0] == "rk4"
    d["model"].update(integrator="implicitfast", timestep_s=0.5 * dt)
    wm2 = build_wing(wing_from_dict(d), 8)
    assert choose_timestep(wm2) == ("implicitfast", 0.5 * dt, pytest.approx(w_max))
    assert wm2.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    d["model"]["timestep_s"] = 3.0 / w_max
    with pytest.raises(ConfigError, match="timestep_s"):
        build_wing(wing_from_dict(d), 8)
    with pytest.raises(ConfigError, match="integrator"):
        choose_timestep(wm, "leapfrog")
    assert [nice_floor(x) for x in (0.00034, 1.0, 7.9e-6)] == [2e-4, 1.0, 5e-6]


def test_measured_integrator_damping():
    """Euler adds no damping to undamped modes (symplectic); MuJoCo's `discrete` is
    backward Euler on this linear chain: ζ = a / √(a² + atan(x)²), a = ½ ln(1 + x²),
    x = ω h (≈ ω h / 2)."""
    wm = build_wing(_undamped(wing_from_dict(uniform_wing_dict())), 8)
    omega, _ = joint_modes(wm)
    h = 1e-3
    assert np.abs(mode_damping(wm.model, "euler", h, omega[:4])).max() < 1e-9
    x = omega[:4] * h
    a = 0.5 * np.log1p(x**2)
    expected = a / np.sqrt(a**2 + np.arctan(x) ** 2)
    assert np.allclose(mode_damping(wm.model, "discrete", h, omega[:4]), expected, rtol=1e-6)


def test_bad_arguments(uav16):
    wing, wm = uav16
    with pytest.raises(ArgumentError, match="method"):
        linearize(wm, method="tustin")
    with pytest.raises(ArgumentError, match="eps"):
        linearize(wm, eps=0.0)
    with pytest.raises(ArgumentError, match="qpos"):
        linearize(wm, qpos=np.zeros(3))
    with pytest.raises(ArgumentError, match="joint_vectors"):
        project_on_modal(wm, ModalModel(wing), np.zeros(5))
    dt0 = wm.model.opt.timestep
    linearize(wm, dt_s=1e-6)
    assert wm.model.opt.timestep == dt0  # restored
    sys = linearize(wm, ctrl=np.zeros(wm.model.nu))
    D = np.asarray(sys.D)
    root = [sys.output_labels.index(n) for n in ("root_M", "root_T")]
    others = [i for i in range(sys.noutputs) if i not in root]
    volts = [i for i, n in enumerate(sys.input_labels) if n.startswith("V[")]
    assert scipy.linalg.norm(D[others]) == 0.0  # positions only
    # the root loads' only feedthrough: the patch torques on the root hinges (clamp reaction)
    assert scipy.linalg.norm(np.delete(D[root], volts, axis=1)) == 0.0
    assert scipy.linalg.norm(D[np.ix_(root, volts)]) > 0.0
