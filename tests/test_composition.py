"""Composable MuJoCo wings: two aeroelastic models in one process, a wing attached under a
moving body with a name prefix, and its aerodynamic generalized forces on the whole tree."""

from __future__ import annotations

import mujoco
import numpy as np
from conftest import WINGS, uniform_wing_dict

from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.mj.aero_callback import AeroCallback
from avc_mj.mj.build import attach_wing, build_wing, wing_model_in
from avc_mj.mj.callbacks import installed
from avc_mj.mj.trim import aero_generalized_forces
from avc_mj.physics.gusts import OneMinusCosine


def _step(wm, cb, n):
    d = mujoco.MjData(wm.model)
    d.qvel[:] = 0.01
    tips = []
    for _ in range(n):
        mujoco.mj_step(wm.model, d)
        tips.append(wm.outputs(d)[:2].copy())
    return np.array(tips)


def test_two_aeroelastic_wings_step_in_one_process() -> None:
    """Each model's callback acts on its own model only: stepping both interleaved, each
    under its own gust, gives exactly (bit for bit) what each gives alone."""
    uav = load_wing(WINGS / "thesis_uav_wing.toml")
    d = uniform_wing_dict()
    d["aero"] = {"rho_kg_m3": 1.225, "speed_m_s": 8.0, "lift_slope_per_rad": 6.283185307179586}
    hale = wing_from_dict(d)
    wa, wb = build_wing(uav, 8), build_wing(hale, 8)
    ga = OneMinusCosine(3.0, 1.0, speed_m_s=uav.aero.speed_m_s)
    gb = OneMinusCosine(6.0, -0.5, speed_m_s=8.0)
    ca = AeroCallback(wa, uav.aero, gust=ga.velocity_m_s)
    cb = AeroCallback(wb, hale.aero, gust=gb.velocity_m_s)
    n = 300
    with installed(ca):
        alone_a = _step(wa, ca, n)
    with installed(cb):
        alone_b = _step(wb, cb, n)
    with installed(ca), installed(cb):
        da, db = mujoco.MjData(wa.model), mujoco.MjData(wb.model)
        da.qvel[:] = db.qvel[:] = 0.01
        both_a, both_b = [], []
        for _ in range(n):
            mujoco.mj_step(wa.model, da)
            mujoco.mj_step(wb.model, db)
            both_a.append(wa.outputs(da)[:2].copy())
            both_b.append(wb.outputs(db)[:2].copy())
    assert mujoco.get_mjcb_passive() is None
    assert np.array_equal(np.array(both_a), alone_a)
    assert np.array_equal(np.array(both_b), alone_b)
    assert np.abs(alone_a).max() > 0 and np.abs(alone_b).max() > 0  # the gusts did act


def _on_a_heaving_body(wing, segments: int, prefix: str):
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    body = spec.worldbody.add_body(name="carrier", pos=[0.0, 0.0, 0.0])
    body.add_joint(name="heave", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
    body.add_joint(name="roll", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[1.0, 0.0, 0.0])
    body.mass = 5.0
    body.inertia = [1.0, 1.0, 1.0]
    attached = attach_wing(body, wing, segments, prefix=prefix)
    model = spec.compile()
    return wing_model_in(spec, model, attached)


def test_attached_wing_is_the_same_wing_with_prefixed_names() -> None:
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    alone = build_wing(wing, 8)
    wm = _on_a_heaving_body(wing, 8, "right_")
    m = wm.model
    assert {m.joint(i).name for i in range(m.njnt)} >= {"heave", "roll", "right_flap1"}
    assert len(wm.joint_names) == alone.model.njnt  # only the wing's own hinges
    assert all(name.startswith("right_") for name in wm.joint_names)
    np.testing.assert_array_equal(
        m.jnt_stiffness[[m.joint(n).id for n in wm.joint_names]], alone.model.jnt_stiffness
    )
    np.testing.assert_array_equal(
        m.dof_damping[wm.flap_dof_adr], alone.model.dof_damping[alone.flap_dof_adr]
    )
    assert len(wm.patch_actuator_ids) == wing.patches.count
    assert len(wm.sensor_adr) == wing.patches.count


def test_aero_on_a_moving_root_is_the_whole_tree_jacobian_transpose() -> None:
    """Under a heaving and rolling carrier body the strip loads come from each segment's own
    velocity, and their generalized forces on every dof (the carrier's included) equal
    MuJoCo's own ``mj_applyFT`` of the same strip forces (to 1e-12)."""
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    wm = _on_a_heaving_body(wing, 8, "w_")
    m, d = wm.model, mujoco.MjData(wm.model)
    rng = np.random.default_rng(4)
    d.qpos[:] = rng.normal(scale=0.05, size=m.nq)
    d.qvel[:] = rng.normal(scale=0.3, size=m.nv)
    cb = AeroCallback(wm, wing.aero, gust=lambda t: 0.3, backend="python")
    q = aero_generalized_forces(cb, m, d)
    lift, moment, drag = cb.strip_loads_now()
    ref = np.zeros(m.nv)
    for k, b in enumerate(cb.bodies):
        e = -d.xmat[b].reshape(3, 3)[:, 1]
        p = d.xpos[b] + cb.offset[k] * e
        force = np.array([-drag[k], 0.0, lift[k]]) * cb.width[k]
        mujoco.mj_applyFT(m, d, force, moment[k] * cb.width[k] * e, p, b, ref)
    assert np.abs(q - ref).max() <= 1e-12 * np.abs(ref).max()
    heave = m.joint("heave").dofadr[0]
    assert abs(q[heave]) > 0.0  # the carrier feels the lift


def test_heaving_root_enters_the_strip_plunge_rate() -> None:
    """A carrier rising at 0.2 m/s with the wing undeformed gives every strip the plunge
    rate 0.2 m/s: the strip lift equals that of a clamped wing whose strips plunge at 0.2 m/s
    (the quasi-steady downwash -ẇ/V), to 1e-12."""
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    wm = _on_a_heaving_body(wing, 8, "w_")
    m, d = wm.model, mujoco.MjData(wm.model)
    d.qvel[m.joint("heave").dofadr[0]] = 0.2
    cb = AeroCallback(wm, wing.aero, backend="python")
    aero_generalized_forces(cb, m, d)
    plunge = cb.state[:, 2]
    np.testing.assert_allclose(plunge, 0.2, rtol=1e-12)
    lift = cb.state[:, 4]
    expected = cb.coef[0] + cb.coef[3] * 0.2
    np.testing.assert_allclose(lift, expected, rtol=1e-12, atol=1e-12)


def test_trim_of_an_attached_wing_equals_the_clamped_wing() -> None:
    """Static aeroelastic equilibrium of the wing's own hinges, the carrier held at qpos0:
    the same angles as the clamped wing's (to 1e-10 rad; nq = nv + 0 here, but the trim no
    longer assumes it)."""
    from dataclasses import replace

    from avc_mj.mj.trim import static_equilibrium

    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    aero = replace(wing.aero, root_incidence_rad=0.01)
    alone = build_wing(wing, 8)
    ref = static_equilibrium(AeroCallback(alone, aero))
    wm = _on_a_heaving_body(wing, 8, "w_")
    got = static_equilibrium(AeroCallback(wm, aero))
    own = [wm.model.joint(n).qposadr[0] for n in wm.joint_names]
    np.testing.assert_allclose(got[own], ref, rtol=0, atol=1e-10)
    carrier = [wm.model.joint(n).qposadr[0] for n in ("heave", "roll")]
    assert np.all(got[carrier] == 0.0)
    assert np.abs(ref).max() > 1e-4  # a real deflection
