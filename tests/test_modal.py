"""The modal model against closed-form beam and shaft results and thesis Appendix A.3."""

import math

import numpy as np
import pytest
from conftest import uniform_wing_dict

from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.modal.model import ModalModel
from avc_mj.physics.shapes import uniform_bending_omega, uniform_torsion_omega

# Thesis Appendix A.3: generalized force per volt of patches 1..12 on bending 1, 2 and
# torsion 1, 2 (the only quantitative UAV result that survived the conversion).
A3 = np.array(
    [
        [-0.000182514, -0.000180903, -0.000179292, -0.000177681, -0.00017607, -0.000174459,
         -0.000172848, -0.000171238, -0.000169628, -0.000168017, -0.000166408, -0.000164798],
        [0.00107019, 0.00103513, 0.00100008, 0.000965045, 0.000930022, 0.00089502,
         0.000860043, 0.0008251, 0.000790195, 0.000755338, 0.000720536, 0.000685798],
        [-0.000318775, -0.000318669, -0.000318532, -0.000318365, -0.000318167, -0.000317938,
         -0.000317679, -0.000317389, -0.000317068, -0.000316717, -0.000316335, -0.000315923],
        [-0.000952287, -0.000949433, -0.000945756, -0.000941258, -0.000935943, -0.000929817,
         -0.000922885, -0.000915151, -0.000906624, -0.000897311, -0.000887219, -0.000876358],
    ]
)  # fmt: skip


def _uniform(nb=5, nt=5, **changes):
    d = uniform_wing_dict(**changes)
    d["model"] = {"bending_modes": nb, "torsion_modes": nt}
    return ModalModel(wing_from_dict(d))


def test_uniform_frequencies_equal_analytic_to_1e_6():
    m = _uniform()
    st = m.wing.structure.sections[0]
    L = m.span_m
    bend = sorted(x.omega_rad_s for x in m.modes if x.kind == "bending")
    tors = sorted(x.omega_rad_s for x in m.modes if x.kind == "torsion")
    exact_b = [
        uniform_bending_omega(n, st.ei_flap_nm2, st.mass_per_length_kg_m, L) for n in range(1, 6)
    ]
    exact_t = [
        uniform_torsion_omega(j, st.gj_nm2, st.torsional_inertia_kg_m, L) for j in range(1, 6)
    ]
    assert np.allclose(bend, exact_b, rtol=1e-6, atol=0)
    assert np.allclose(tors, exact_t, rtol=1e-6, atol=0)


def test_damping_law_gives_zeta_on_the_reference_modes():
    m = _uniform(3, 3)
    zeta = m.wing.structure.damping_ratio
    first_b = min((x for x in m.modes if x.kind == "bending"), key=lambda x: x.omega_rad_s)
    first_t = min((x for x in m.modes if x.kind == "torsion"), key=lambda x: x.omega_rad_s)
    assert first_b.damping_ratio == pytest.approx(zeta, rel=1e-9)
    assert first_t.damping_ratio == pytest.approx(zeta, rel=1e-9)
    # stiffness-proportional: ζ grows as ω (ζ_n = ζ ω_n / ω_1) within each family
    for x in m.modes:
        ref = first_b if x.kind == "bending" else first_t
        assert x.damping_ratio == pytest.approx(zeta * x.omega_rad_s / ref.omega_rad_s, rel=1e-9)


def test_forty_modes_with_cg_offset_are_positive_definite_and_finite():
    m = _uniform(20, 20, cg_chord=0.6)
    assert np.all(np.isfinite(m.M)) and np.all(np.isfinite(m.K))
    assert np.abs(m.M - m.M.T).max() <= 1e-14 * np.abs(m.M).max()
    np.linalg.cholesky(m.M)  # raises if not positive definite
    np.linalg.cholesky(m.K)
    assert any(x.kind == "coupled" for x in m.modes)


def test_static_tip_deflection_converges_to_pl3_over_3ei():
    m = _uniform(6, 1)
    st = m.wing.structure.sections[0]
    w, _ = m.static_tip(force_n=10.0)
    exact = 10.0 * m.span_m**3 / (3 * st.ei_flap_nm2)
    assert abs(w / exact - 1) < 1e-3


@pytest.mark.parametrize("nt", [1, 5, 20, 40])
def test_static_tip_twist_converges_to_tl_over_gj_at_the_known_rate(nt):
    """With N sine modes the tip flexibility is (8L/π²GJ) Σ_{j<=N} 1/(2j−1)²: first order."""
    m = _uniform(1, nt)
    st = m.wing.structure.sections[0]
    _, th = m.static_tip(torque_nm=5.0)
    exact = 5.0 * m.span_m / st.gj_nm2
    partial = 8 / math.pi**2 * sum(1 / (2 * j - 1) ** 2 for j in range(1, nt + 1))
    assert th / exact == pytest.approx(partial, rel=1e-10)
    # tail 8/π² Σ_{j>N} 1/(2j−1)² < 2/(π² N): the error falls as 1/N
    assert abs(th / exact - 1) < 2 / (math.pi**2 * nt)


def _patch_wing(angle_deg):
    d = uniform_wing_dict()
    d["patches"] = {
        "count": 1, "length_m": 1.0, "width_m": 0.05, "thickness_m": 0.001,
        "angle_deg": angle_deg, "youngs_modulus_pa": 63e9, "shear_modulus_pa": 26e9,
        "d31_m_v": -190e-12, "max_field_v_m": 600e3, "first_start_m": 2.0,
    }  # fmt: skip
    return ModalModel(wing_from_dict(d))


def test_patch_angle_limits_and_ratio():
    m0 = _patch_wing(0.0)
    assert np.all(m0.Eu[m0.nb :] == 0.0) and np.all(m0.Eu[: m0.nb] != 0.0)
    m90 = _patch_wing(90.0)
    bend90 = np.abs(m90.Eu[: m90.nb]).max()
    assert bend90 < 1e-12 * np.abs(m0.Eu[: m0.nb]).max()
    for beta in (3.0, 9.0, 30.0, 60.0):
        m = _patch_wing(beta)
        a = m.actions
        ratio = a.twist_nm_per_v[0] / a.bending_nm_per_v[0]
        assert ratio == pytest.approx(2 * 26e9 / 63e9 * math.tan(math.radians(beta)), rel=1e-12)


def test_thesis_appendix_a3_reproduced_within_5_percent(uav_path):
    m = ModalModel(load_wing(uav_path))
    assert m.Eu.shape == A3.shape
    rel = np.abs(m.Eu - A3) / np.abs(A3)
    assert rel.max() < 0.05, f"worst coefficient off by {100 * rel.max():.2f} %"
    assert np.all(np.sign(m.Eu) == np.sign(A3))


def test_state_space_names_and_static_gain(uav_path):
    m = ModalModel(load_wing(uav_path))
    ss = m.state_space()
    assert ss.input_labels[-2:] == ["F_tip", "T_tip"]
    assert ss.output_labels[:4] == ["tip_w", "tip_theta", "root_M", "root_T"]
    assert ss.state_labels[0] == "q[0]" and ss.state_labels[m.n] == "qdot[0]"
    g = -ss.C @ np.linalg.solve(ss.A, ss.B)
    w, th = m.static_tip(force_n=1.0)
    assert g[0, -2] == pytest.approx(w, rel=1e-10)
    assert g[1, -2] == pytest.approx(th, rel=1e-10, abs=1e-14)


def test_stepped_section_static_tip_converges_to_unit_load_integral():
    """Piecewise sections: w_tip = P ∫ (L − s)² / EI(s) ds (unit-load method).

    The true curvature jumps at the step and every assumed mode is smooth, so the Galerkin
    error falls only as 1/N (measured: 0.59 % at 20 modes, 0.30 % at 40).
    """
    L, step, ei_root, ei_out = 16.0, 6.0, 5.0e4, 2.0e4
    exact = (L**3 - (L - step) ** 3) / 3 / ei_root + (L - step) ** 3 / 3 / ei_out
    err = {}
    for nb in (20, 40):
        d = uniform_wing_dict(ei_flap_nm2=ei_out)
        d["structure"]["sections"] = [{"start_m": 0.0, "end_m": step, "ei_flap_nm2": ei_root}]
        d["model"] = {"bending_modes": nb, "torsion_modes": 1}
        w, _ = ModalModel(wing_from_dict(d)).static_tip(force_n=1.0)
        err[nb] = abs(w / exact - 1)
    assert err[20] < 1e-2
    assert 0.4 < err[40] / err[20] < 0.6  # first order in the mode count
