"""The segmented MuJoCo wing against beam theory, exact discrete results and its MJCF files."""

import subprocess
import sys
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import scipy.linalg
from conftest import WINGS, uniform_wing_dict

from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.mj.build import SHIPPED_MJCF, build_wing, without_patches
from avc_mj.modal.model import ModalModel
from avc_mj.physics.piezo import patch_actions
from avc_mj.physics.shapes import uniform_bending_omega, uniform_torsion_omega


def _uniform(**changes):
    return wing_from_dict(uniform_wing_dict(**changes))


def _block_frequencies(wm, dofs, count):
    m, d = wm.model, mujoco.MjData(wm.model)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    K = np.diag(m.jnt_stiffness[m.dof_jntid])
    ix = np.ix_(dofs, dofs)
    return np.sqrt(scipy.linalg.eigh(K[ix], M[ix], eigvals_only=True)[:count])


def _frequency_errors(wing, n):
    wm = build_wing(wing, n)
    st, span = wing.structure.sections[0], wing.span_m
    exact_b = [uniform_bending_omega(k, st.ei_flap_nm2, st.mass_per_length_kg_m, span)
               for k in (1, 2, 3)]  # fmt: skip
    exact_t = [uniform_torsion_omega(k, st.gj_nm2, st.torsional_inertia_kg_m, span)
               for k in (1, 2)]  # fmt: skip
    b = _block_frequencies(wm, wm.flap_dof_adr, 3) / exact_b - 1
    t = _block_frequencies(wm, wm.twist_dof_adr, 2) / exact_t - 1
    return np.concatenate([b, t])


def test_uniform_frequencies_converge_second_order_within_targets():
    """Targets: ≤ 1 % at N = 16, ≤ 0.5 % at N = 32 (first 3 bending, first 2 torsion); a
    second-order layout quarters the error when N doubles (ratio 4, accepted 3–5)."""
    wing = _uniform()
    e16, e32 = _frequency_errors(wing, 16), _frequency_errors(wing, 32)
    print("\nN=16 error %:", np.round(100 * e16, 4), "\nN=32 error %:", np.round(100 * e32, 4))
    assert np.all(np.abs(e16) <= 0.01)
    assert np.all(np.abs(e32) <= 0.005)
    ratio = e16 / e32
    print("ratio:", np.round(ratio, 3))
    assert np.all((ratio > 3.0) & (ratio < 5.0))


def test_static_tip_loads_match_the_exact_discrete_beam():
    """Hinge j at h_j = (j − ½) ds carries exactly the moment F (L − h_j), so the tip
    deflection is the midpoint rule F ds/EI Σ (L − h_j)², which is F L³/(3 EI) (1 − 1/(4N²));
    the twist is T L / GJ exactly; the extrapolated root moment is F L exactly."""
    wing = _uniform()
    n = 16
    wm = build_wing(wing, n)
    st, span = wing.structure.sections[0], wing.span_m
    m, d = wm.model, mujoco.MjData(wm.model)
    K = np.diag(m.jnt_stiffness[m.dof_jntid])
    scale = 1e-6  # evaluate the kinematics at a tiny multiple: geometric terms ~1e-12
    for act, load in ((wm.tip_force_actuator_id, "F"), (wm.tip_torque_actuator_id, "T")):
        d.ctrl[:] = 0.0
        d.ctrl[act] = 1.0
        d.qpos[:] = 0.0
        mujoco.mj_forward(m, d)
        d.qpos[:] = scale * np.linalg.solve(K, d.qfrc_actuator)
        mujoco.mj_forward(m, d)
        out = dict(zip(wm.output_names, wm.outputs(d) / scale, strict=True))
        if load == "F":
            ds = span / n
            exact = ds / st.ei_flap_nm2 * np.sum((span - wm.hinge_s_m) ** 2)
            assert exact == pytest.approx(
                span**3 / (3 * st.ei_flap_nm2) * (1 - 1 / (4 * n * n)), rel=1e-12
            )
            assert out["tip_w"] == pytest.approx(exact, rel=1e-9)
            assert out["root_M"] == pytest.approx(span, rel=1e-9)
            assert abs(out["tip_theta"]) < 1e-12
        else:
            assert out["tip_theta"] == pytest.approx(span / st.gj_nm2, rel=1e-9)
            assert out["root_T"] == pytest.approx(1.0, rel=1e-9)
            assert abs(out["tip_w"]) < 1e-9 * span


def test_mass_matrix_equals_line_integrals_with_cg_offset():
    """Rigid-chain entries about hinge 1 (at ds/2) against the integrals over [ds/2, L]:
    M_ff = ∫ m (s − h)² ds, M_tt = ∫ I_θ ds, M_ft = −∫ m e (s − h) ds (cg e aft)."""
    wing = _uniform(cg_chord=0.55)
    n = 8
    wm = build_wing(wing, n)
    st, span = wing.structure.sections[0], wing.span_m
    m, d = wm.model, mujoco.MjData(wm.model)
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    f, t = wm.flap_dof_adr[0], wm.twist_dof_adr[0]
    length = span - 0.5 * span / n
    mu, e = st.mass_per_length_kg_m, st.cg_offset_m
    assert e == pytest.approx(0.05)
    assert m.body_mass.sum() == pytest.approx(mu * length, rel=1e-12)
    assert M[f, f] == pytest.approx(mu * length**3 / 3, rel=1e-12)
    assert M[t, t] == pytest.approx(st.torsional_inertia_kg_m * length, rel=1e-12)
    assert M[f, t] == pytest.approx(-mu * e * length**2 / 2, rel=1e-12)


def test_piecewise_sections_give_harmonic_mean_hinge_stiffness():
    d = uniform_wing_dict()
    d["structure"]["sections"] = [{"start_m": 0.0, "end_m": 1.3, "ei_flap_nm2": 5.0e4,
                                   "gj_nm2": 3.0e4}]  # fmt: skip
    wing = wing_from_dict(d)
    wm = build_wing(wing, 16)  # ds = 1 m: cell 2 = [1, 2] holds the boundary at 1.3
    assert wm.flap_stiffness_nm_rad[0] == pytest.approx(5.0e4, rel=1e-12)
    assert wm.flap_stiffness_nm_rad[1] == pytest.approx(1 / (0.3 / 5.0e4 + 0.7 / 2.0e4), rel=1e-12)
    assert wm.twist_stiffness_nm_rad[1] == pytest.approx(1 / (0.3 / 3.0e4 + 0.7 / 1.0e4), rel=1e-12)
    assert wm.flap_stiffness_nm_rad[5] == pytest.approx(2.0e4, rel=1e-12)


def test_patch_tendons_apply_exactly_the_per_volt_moments():
    """qfrc_actuator per volt = m_b f_j on flap hinges and m_t f_j on twist hinges, f_j the
    share of hinge j's rotation under the patch: ∫_covered ds/EI ÷ ∫_cell ds/EI (GJ for
    twist). Without patch stiffness f_j is the covered length fraction, exactly; with it,
    f_j is checked against a fine midpoint integration of 1/EI(s)."""
    for stiff in (False, True):
        wing = load_wing(
            WINGS / "thesis_uav_wing.toml", overrides={"patches": {"include_stiffness": stiff}}
        )
        wm = build_wing(wing, 32)
        modal = ModalModel(wing, 1, 1)
        acts = patch_actions(wing.patches, wing.structure)
        m, d = wm.model, mujoco.MjData(wm.model)
        edges = wm.cell_edges_m
        ds = wm.segment_length_m
        fine = (np.arange(200_000) + 0.5) * (wing.span_m / 200_000)
        props = modal.section_arrays(fine)
        for k, a in enumerate(wm.patch_actuator_ids):
            d.ctrl[:] = 0.0
            d.ctrl[a] = 1.0
            mujoco.mj_forward(m, d)
            lo, hi = acts.bounds_m[k]
            flap, twist = d.qfrc_actuator[wm.flap_dof_adr], d.qfrc_actuator[wm.twist_dof_adr]
            if not stiff:
                cover = np.clip(np.minimum(hi, edges[1:]) - np.maximum(lo, edges[:-1]), 0, None)
                cover = cover / ds
                assert np.allclose(flap, acts.bending_nm_per_v[k] * cover, rtol=1e-12, atol=1e-18)
                assert np.allclose(twist, acts.twist_nm_per_v[k] * cover, rtol=1e-12, atol=1e-18)
                assert flap.sum() == pytest.approx(
                    acts.bending_nm_per_v[k] * (hi - lo) / ds, rel=1e-12
                )
            else:
                cell = np.searchsorted(edges, fine) - 1
                inside = (fine >= lo) & (fine < hi)
                for key, got, per_volt in (
                    ("ei_nm2", flap, acts.bending_nm_per_v[k]),
                    ("gj_nm2", twist, acts.twist_nm_per_v[k]),
                ):
                    flex = 1.0 / props[key]
                    share = np.bincount(cell, flex * inside, len(edges) - 1) / np.bincount(
                        cell, flex, len(edges) - 1
                    )
                    assert np.allclose(got, per_volt * share, rtol=2e-4, atol=1e-12 * abs(per_volt))
        assert m.actuator_ctrlrange[a] == pytest.approx([-1500.0, 1500.0])
    assert wm.v_max_v == pytest.approx(acts.v_max_v)


def test_damping_gives_zeta_on_the_first_bending_and_torsion_modes():
    wing = _uniform()
    wm = build_wing(wing, 16)
    m = wm.model
    for dofs in (wm.flap_dof_adr, wm.twist_dof_adr):
        mujoco.mj_forward(m, data := mujoco.MjData(m))
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, data, M)
        ix = np.ix_(dofs, dofs)
        K = np.diag(m.jnt_stiffness[m.dof_jntid])[ix]
        D = np.diag(m.dof_damping)[ix]
        n = len(dofs)
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(M[ix], K), -np.linalg.solve(M[ix], D)]])  # fmt: skip
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag > 0]
        first = lam[np.argmin(np.abs(lam))]
        # modal ω_ref (5 modes) and the chain's ω_1 differ by the O(ds²) chain error
        assert -first.real / abs(first) == pytest.approx(wing.structure.damping_ratio, rel=2e-3)


def test_lag_hinges_only_with_ei_lag_and_their_frequency():
    assert "lag1" not in build_wing(_uniform(), 8).joint_names
    ei_lag = 4.0e6
    wing = _uniform(ei_lag_nm2=ei_lag)
    wm = build_wing(wing, 32)
    assert len(wm.lag_dof_adr) == 32
    st = wing.structure.sections[0]
    exact = uniform_bending_omega(1, ei_lag, st.mass_per_length_kg_m, wing.span_m)
    # measured −0.10 %: the chain error (as flap, +0.02 %) plus the chordwise rotary inertia
    # I_θ of the segments about z, a Rayleigh-beam effect of order (I_θ/m)(λ₁/L)² = 0.18 %
    omega = _block_frequencies(wm, wm.lag_dof_adr, 1)[0]
    assert omega == pytest.approx(exact, rel=2e-3)


def test_bad_arguments_raise_argument_error():
    wing = _uniform()
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ArgumentError, match="segments"):
            build_wing(wing, bad)
    assert build_wing(wing, 1).segments == 1  # a typical section, from code only
    with pytest.raises(ArgumentError, match="gravity"):
        build_wing(wing, 4, gravity_m_s2=float("nan"))
    d = uniform_wing_dict()
    d["structure"]["sections"] = [{"start_m": 0.0, "end_m": 2.0, "ei_lag_nm2": 1e6}]
    with pytest.raises(ConfigError, match="ei_lag"):
        build_wing(wing_from_dict(d), 4)


def test_names_order_and_gravity_parameter():
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    wm = build_wing(wing, 16, gravity_m_s2=9.80665)
    m = wm.model
    assert m.opt.gravity == pytest.approx([0.0, 0.0, -9.80665])
    assert wm.output_names[:4] == ["tip_w", "tip_theta", "root_M", "root_T"]
    assert wm.output_names[4:] == [f"s[{k}]" for k in range(12)]
    names = [m.sensor(i).name for i in range(m.nsensor)]
    assert names == ["tip_w", "tip_theta", "root_M", "root_T"] + [f"s{k}" for k in range(1, 13)] + [
        f"sdot{k}" for k in range(1, 13)] + ["tip_quat", "root_slope", "root_Mdot", "root_Tdot",
        "root_slope_dot"] + [f"u{k}" for k in range(1, 13)]  # fmt: skip
    assert list(wm.patch_actuator_ids) == list(range(12))
    assert (wm.tip_force_actuator_id, wm.tip_torque_actuator_id) == (12, 13)
    assert wm.node_s_m[-1] == pytest.approx(wing.span_m)
    assert wm.hinge_s_m[0] == pytest.approx(0.5)


@pytest.mark.parametrize("wing_path", list(SHIPPED_MJCF))
def test_checked_in_mjcf_is_up_to_date(wing_path):
    text = build_wing(load_wing(wing_path)).to_xml()
    on_disk = SHIPPED_MJCF[wing_path].read_text(encoding="utf-8")
    assert text == on_disk, (
        f"{SHIPPED_MJCF[wing_path].name} is out of date: run `python -m avc_mj.mj.build`"
    )


_PLAIN_LOAD = """
import sys, mujoco, numpy as np
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
mujoco.mj_step(m, d)
assert not any(k.startswith("avc_mj") for k in sys.modules)
print(m.nv, m.nu, m.nsensordata, repr(float(m.body_mass.sum())), repr(float(m.opt.timestep)))
"""


@pytest.mark.parametrize("wing_path", list(SHIPPED_MJCF))
def test_checked_in_mjcf_loads_in_plain_mujoco(wing_path):
    xml = SHIPPED_MJCF[wing_path]
    res = subprocess.run([sys.executable, "-c", _PLAIN_LOAD, str(xml)], capture_output=True,
                         text=True, check=True, cwd=xml.parent)  # fmt: skip
    nv, nu, nsd, mass, dt = res.stdout.split()
    wm = build_wing(load_wing(wing_path))
    m = wm.model
    assert (int(nv), int(nu), int(nsd)) == (m.nv, m.nu, m.nsensordata)
    # the MJCF writer prints 6 significant digits
    assert float(mass) == pytest.approx(m.body_mass.sum(), rel=1e-5)
    assert float(dt) == m.opt.timestep


def test_without_patches_keeps_structure():
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    bare = without_patches(wing)
    assert bare.patches is None and bare.structure == wing.structure
    wm = build_wing(replace(bare, name="bare"), 8)
    assert len(wm.patch_actuator_ids) == 0 and wm.output_names[-1] == "root_T"
