"""The MuJoCo aerodynamic callback against MuJoCo's own Jacobians and the modal model."""

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from conftest import WINGS

from avc_mj.bridge.projection import hinge_matrix
from avc_mj.config.wing import load_wing
from avc_mj.core.errors import AvcMjError
from avc_mj.mj.aero_callback import AeroCallback
from avc_mj.mj.build import build_wing
from avc_mj.mj.callbacks import installed
from avc_mj.mj.trim import aero_generalized_forces, static_equilibrium
from avc_mj.modal.aero import modal_aero, trim_deflection
from avc_mj.modal.model import ModalModel


@pytest.fixture(scope="module")
def uav():
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    return wing, build_wing(wing, 32)


def test_kernel_equals_mj_apply_ft_and_numba_equals_python(uav):
    wing, wm = uav
    m, d = wm.model, mujoco.MjData(wm.model)
    rng = np.random.default_rng(1)
    d.qpos[:] = rng.normal(scale=0.05, size=m.nq)
    d.qvel[:] = rng.normal(scale=0.3, size=m.nv)
    fast = AeroCallback(wm, wing.aero, gust=lambda t: 0.7, backend="numba")
    slow = AeroCallback(wm, wing.aero, gust=lambda t: 0.7, backend="python")
    qf, qs = aero_generalized_forces(fast, m, d), aero_generalized_forces(slow, m, d)
    assert np.abs(qf - qs).max() <= 1e-12 * np.abs(qs).max()
    lift, moment, drag = slow.strip_loads_now()
    ref = np.zeros(m.nv)
    for k, b in enumerate(slow.bodies):
        e = -d.xmat[b].reshape(3, 3)[:, 1]
        p = d.xpos[b] + slow.offset[k] * e
        force = np.array([-drag[k], 0.0, lift[k]]) * slow.width[k]
        mujoco.mj_applyFT(m, d, force, moment[k] * slow.width[k] * e, p, b, ref)
    assert np.abs(qf - ref).max() <= 1e-12 * np.abs(ref).max()


def test_generalized_forces_projected_on_modes_match_modal_model(uav):
    """Thesis modes (2 bending + 2 torsion) at 32 segments: the vector of generalized forces
    agrees to 1 % (measured 0.26 %); each component to 3 % (measured <= 2.3 %: the second
    modes carry the O(ds²) shape error of the chain). With 3 bending modes the vector
    difference is 1.2 %, falling as ds² with more segments."""
    wing, wm = uav
    modal = ModalModel(wing, 2, 2)
    H = hinge_matrix(wm, modal)
    rng = np.random.default_rng(2)
    q = rng.normal(scale=1e-2, size=modal.n)
    qd = rng.normal(scale=1e-2, size=modal.n)
    gust = 0.5
    m, d = wm.model, mujoco.MjData(wm.model)
    d.qpos[:] = H @ q
    d.qvel[:] = H @ qd
    cb = AeroCallback(wm, wing.aero, gust=lambda t: gust)
    Q_mj = H.T @ aero_generalized_forces(cb, m, d)
    a = modal_aero(modal, wing.aero)
    Q_modal = -a.k_aero @ q - a.d_aero @ qd + a.gust_force * gust + a.steady_force
    rel = np.linalg.norm(Q_mj - Q_modal) / np.linalg.norm(Q_modal)
    print(f"generalized aero forces: vector difference {100 * rel:.3f} %")
    assert rel < 0.01, f"relative difference {100 * rel:.3f} %"
    assert np.all(np.abs(Q_mj - Q_modal) < 0.03 * np.abs(Q_modal))


def test_static_tip_at_steady_angle_of_attack_matches_modal(uav):
    wing, _ = uav
    # 0.5°: a 8 cm tip deflection, where the chain's geometric nonlinearity stays ~0.1 %
    # (at 2° the MuJoCo tip is 1.1 % above the linear modal one)
    # cd0 = 0: the chordwise drag on the bent wing twists it in MuJoCo (a geometric coupling
    # the linear modal model does not have): with cd0 = 0.01 the MuJoCo tip twist is 0.7 %
    # higher; without drag both agree to 0.02 %
    aero = replace(wing.aero, root_incidence_rad=math.radians(0.5), cd0=0.0)
    wm = build_wing(wing, 32)
    m, d = wm.model, mujoco.MjData(wm.model)
    alpha = static_equilibrium(AeroCallback(wm, aero))
    d.qpos[:] = alpha
    mujoco.mj_forward(m, d)
    out = dict(zip(wm.output_names, wm.outputs(d), strict=True))
    # the patch layers make EI and GJ step near the root and every sine torsion shape has
    # zero slope at the tip, so the modal static solution converges only as 1/N: 20
    # bending + 60 torsion modes put its own error near 0.1 % (20 + 20: twist 0.8 % low)
    modal = ModalModel(wing, 20, 60)
    q = trim_deflection(modal, aero)
    w_map, t_map = modal.displacement_maps(np.array([modal.span_m]))
    w_modal, th_modal = float(w_map[0] @ q), float(t_map[0] @ q)
    print(
        f"static tip w: MuJoCo {out['tip_w']:.6g} m, modal {w_modal:.6g} m; "
        f"twist: MuJoCo {out['tip_theta']:.6g} rad, modal {th_modal:.6g} rad"
    )
    assert out["tip_w"] == pytest.approx(w_modal, rel=0.01)
    assert out["tip_theta"] == pytest.approx(th_modal, rel=0.01)


def test_only_one_callback_at_a_time_and_restored(uav):
    wing, wm = uav
    a = AeroCallback(wm, wing.aero)
    b = AeroCallback(wm, wing.aero)
    # (compile models before installing: MuJoCo's compiler cannot call a Python callback)
    other = build_wing(wing, 8)
    assert mujoco.get_mjcb_passive() is None
    with installed(a):
        with pytest.raises(AvcMjError, match="one callback per model"):
            with installed(b):
                pass
        # a model that is not the callback's own is left alone
        d = mujoco.MjData(other.model)
        d.qvel[:] = 1.0
        mujoco.mj_forward(other.model, d)
        passive_with = d.qfrc_passive.copy()
    assert mujoco.get_mjcb_passive() is None
    mujoco.mj_forward(other.model, d)
    assert np.array_equal(passive_with, d.qfrc_passive)
