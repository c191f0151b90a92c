"""The MuJoCo slewing beam: a motor-driven hub hinge and the arm as a hinge chain, via MjSpec.

Layout (the midpoint-hinge chain of :mod:`avc_mj.mj.build`, second order in ds): the hub
body turns on hinge ``slew`` about +z (gravity plays no part: every hinge is vertical). The
arm lies along the hub's +x from the clamp at x = R; N bodies ``seg{j}`` are centred at the
nodes s_j = j·ds (ds = L/N), body j spanning [s_j − ds/2, s_j + ds/2] (the tip body
[L − ds/2, L], with the tip mass and its inertia at s = L); the root half segment [0, ds/2]
is a jointless body ``root_piece`` welded to the hub. Hinge ``bend{j}`` (axis +z, positive
= arm bent towards +y, i.e. v″ > 0) sits at (j − ½)·ds with stiffness EI/ds and damping
(2ζ/ω₁)·EI/ds (ω₁: the analytic first clamped frequency, the same law as the modal model).

Motor (note Eq. 6): actuator ``motor`` on ``slew`` with gear r K_T α_m, ctrl = v_m limited
to ±max_voltage_v and bias β_m/α_m (so the torque is r K_T (α_m v_m + β_m)); joint armature
r² J_m, damping C_v, and ``frictionloss`` set every step by
:func:`avc_mj.physics.slewing.friction_level_nm` (r T_f in the stick band, C_c outside).

Piezo: actuator k is a fixed tendon ``act{k}`` (coefficient = share of each hinge cell
under the actuator) driven by a motor of gear G_a × (moment per plate volt), ctrl = command
volts; sensor k is a tendon ``sen{k}`` read by ``tendonpos`` (= [v′] across the plate; the
volts are G_s C_s⁻¹ × charge per slope × that). ``tip_los`` is the tip site's position in
the hub frame (its y: the line-of-sight error from the rigid line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from avc_mj.config.slewing import SlewingConfig
from avc_mj.core.errors import ArgumentError
from avc_mj.mj.integrator import DEFAULT_SAFETY, nice_floor, stiffness_and_mass
from avc_mj.physics.slewing import (
    actuator_moment_per_command_nm_v,
    analytic_omegas_rad_s,
    friction_level_nm,
    sensor_volts_per_slope,
)

#: Largest ω·dt on the highest kept mode for an automatic step: Euler's phase error on a mode
#: is about (ω dt)²/24, 1 % at 0.5. A numerical choice, not physics.
ACCURACY_OMEGA_DT = 0.5

#: ``solimp`` of the hub's dry-friction constraint (impedance 0.99 to 0.9999: MuJoCo's default
#: 0.9–0.95 lets a held hub creep; measured in docs/slewing.md). Numerical, not physics.
FRICTION_SOLIMP = [0.99, 0.9999, 0.001, 0.5, 2.0]

#: Relative margin keeping the body inertia's triangle inequality strict (as in build.py).
TRIANGLE_MARGIN = 5e-5


@dataclass
class SlewModel:
    """A compiled MuJoCo slewing beam and the indices the simulator needs."""

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    cfg: SlewingConfig
    segments: int
    hub_qpos_adr: int
    hub_dof_adr: int
    bend_qpos_adr: np.ndarray
    bend_dof_adr: np.ndarray
    motor_actuator_id: int
    piezo_actuator_ids: np.ndarray
    sensor_adr: np.ndarray  # tendonpos of each piezo sensor
    tip_los_adr: int  # y of the tip in the hub frame
    tip_site_id: int
    segment_body_ids: np.ndarray
    sensor_v_per_rad: float

    def sensor_volts(self, data: mujoco.MjData) -> np.ndarray:
        """Sensor outputs v_s (V), Eq. 5 read from the tendon lengths (zeros: rigid arm)."""
        if not self.sensor_adr.size:
            return np.zeros(self.cfg.sensors.count)
        return self.sensor_v_per_rad * data.sensordata[self.sensor_adr]

    def tip_los_m(self, data: mujoco.MjData) -> float:
        """Tip displacement from the rigid line (m)."""
        return float(data.sensordata[self.tip_los_adr])

    def update_friction(self, data: mujoco.MjData) -> float:
        """Set the hub's frictionloss for this step from its rate; returns the level (N·m)."""
        level = friction_level_nm(self.cfg.motor, float(data.qvel[self.hub_dof_adr]))
        self.model.dof_frictionloss[self.hub_dof_adr] = level
        return level


def _combine(
    parts: list[tuple[float, np.ndarray, np.ndarray]],
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of rigidly joined parts (parallel axis)."""
    mass = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _rod(
    cfg: SlewingConfig, a_m: float, b_m: float, origin_m: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """The arm over [a, b] as a rod along x (frame origin at station ``origin_m``).

    I_zz = mℓ³/12 (in-plane: Euler–Bernoulli, no section rotary inertia), I_yy adds the
    vertical section extent and I_xx is the section's; only I_zz enters the planar motion.
    """
    b = cfg.beam
    ell = b_m - a_m
    m = b.mass_per_length_kg_m * ell
    izz = m * ell**2 / 12.0
    ixx = m * b.height_m**2 / 12.0
    return m, np.array([0.5 * (a_m + b_m) - origin_m, 0.0, 0.0]), np.diag([ixx, izz + ixx, izz])


def _set_inertial(body: mujoco.MjsBody, parts: list) -> None:
    mass, com, inertia = _combine(parts)
    body.mass = mass
    body.ipos = com
    body.inertia = np.diag(inertia) * np.array([1.0, 1.0 - TRIANGLE_MARGIN, 1.0])
    body.explicitinertial = True


def build_slewing(
    cfg: SlewingConfig, segments: int | None = None, *, rigid_arm: bool = False
) -> SlewModel:
    """Build and compile the MuJoCo slewing beam (time step: :func:`auto_timestep_s`).

    Parameters
    ----------
    cfg : SlewingConfig
        The validated file.
    segments : int, optional
        Number of arm segments N (default ``cfg.model.segments``).
    rigid_arm : bool
        Weld the segments (no bend hinges): the rigid slew of the motor and friction checks.
    """
    n = cfg.model.segments if segments is None else segments
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ArgumentError("segments", segments, "an integer >= 2 (or None: the file's)")
    n = int(n)
    b, hub, motor = cfg.beam, cfg.hub, cfg.motor
    L, R = b.length_m, hub.radius_m
    ds = L / n
    k = b.ei_nm2 / ds
    omega1 = float(analytic_omegas_rad_s(cfg, "clamped", 1)[0])

    spec = mujoco.MjSpec()
    spec.modelname = cfg.name
    spec.compiler.degree = False
    spec.option.gravity = [0.0, 0.0, 0.0]
    hub_body = spec.worldbody.add_body(name="hub", pos=[0.0, 0.0, 0.0])
    # Hub and clamp: only I_zz = J_hub matters; a disc of radius R with that inertia.
    j_hub = hub.inertia_kg_m2
    hub_parts = [(2.0 * j_hub / max(R, ds) ** 2, np.zeros(3), np.diag([j_hub, j_hub, j_hub]))]
    _set_inertial(hub_body, hub_parts)
    hub_body.add_joint(
        name="slew",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, 1.0],
        armature=motor.reflected_inertia_kg_m2,
        damping=[motor.viscous_nms_rad, 0.0, 0.0],
        frictionloss=motor.breakaway_nm,
    )
    hub_body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[max(R, ds), 0.5 * b.height_m, 0.0],
        contype=0,
        conaffinity=0,
        mass=0.0,
        rgba=[0.4, 0.4, 0.45, 1.0],
    )
    root = hub_body.add_body(name="root_piece", pos=[R, 0.0, 0.0])
    _set_inertial(root, [_rod(cfg, 0.0, 0.5 * ds, 0.0)])
    _visual(root, cfg, 0.0, 0.5 * ds, 0.0)
    root.add_site(name="clamp", pos=[0.0, 0.0, 0.0])

    parent, parent_hinge = root, 0.0
    for j in range(n):
        node = (j + 1) * ds
        hinge = node - 0.5 * ds
        lo, hi = hinge, min(node + 0.5 * ds, L)
        body = parent.add_body(name=f"seg{j + 1}", pos=[hinge - parent_hinge, 0.0, 0.0])
        parts = [_rod(cfg, lo, hi, hinge)]
        if j == n - 1:
            tip_i = b.tip_inertia_kg_m2
            parts.append((b.tip_mass_kg, np.array([L - hinge, 0.0, 0.0]), np.diag([tip_i] * 3)))
        _set_inertial(body, [p for p in parts if p[0] > 0.0])
        if not rigid_arm:
            body.add_joint(
                name=f"bend{j + 1}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[0.0, 0.0, 1.0],
                stiffness=[k, 0.0, 0.0],
                damping=[2.0 * b.damping_ratio / omega1 * k, 0.0, 0.0],
            )
        _visual(body, cfg, lo, hi, hinge)
        parent, parent_hinge = body, hinge
    parent.add_site(name="tip", pos=[L - parent_hinge, 0.0, 0.0])
    if b.tip_mass_kg > 0.0:
        parent.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[2.0 * b.height_m / 2, 0.0, 0.0],
            pos=[L - parent_hinge, 0.0, 0.0],
            contype=0,
            conaffinity=0,
            mass=0.0,
            rgba=[0.8, 0.5, 0.2, 1.0],
        )

    act = spec.add_actuator(name="motor", target="slew")
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.set_to_motor()
    act.gear = [
        motor.gear_ratio * motor.torque_constant_nm_a * motor.amplifier_gain_a_v,
        0,
        0,
        0,
        0,
        0,
    ]
    act.biasprm = [motor.amplifier_bias_a / motor.amplifier_gain_a_v] + [0.0] * 9
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = [-motor.max_voltage_v, motor.max_voltage_v]

    edges = ds * np.arange(n + 1)
    gear = actuator_moment_per_command_nm_v(cfg)
    v_cmd = cfg.actuators.max_command_v
    piezo = [] if rigid_arm else list(enumerate(cfg.actuators.bounds_m()))
    for i, (a0, a1) in piezo:
        _coverage_tendon(spec, f"act{i + 1}", edges, a0, a1)
        pa = spec.add_actuator(name=f"act{i + 1}", target=f"act{i + 1}")
        pa.trntype = mujoco.mjtTrn.mjTRN_TENDON
        pa.set_to_motor()
        pa.gear = [gear, 0, 0, 0, 0, 0]
        pa.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        pa.ctrlrange = [-v_cmd, v_cmd]
    S, O = mujoco.mjtSensor, mujoco.mjtObj
    sensors = [] if rigid_arm else list(enumerate(cfg.sensors.bounds_m()))
    for i, (s0, s1) in sensors:
        _coverage_tendon(spec, f"sen{i + 1}", edges, s0, s1)
        spec.add_sensor(
            name=f"sen{i + 1}",
            type=S.mjSENS_TENDONPOS,
            objtype=O.mjOBJ_TENDON,
            objname=f"sen{i + 1}",
        )
    spec.add_sensor(
        name="tip_los",
        type=S.mjSENS_FRAMEPOS,
        objtype=O.mjOBJ_SITE,
        objname="tip",
        reftype=O.mjOBJ_BODY,
        refname="hub",
    )
    model = spec.compile()
    _apply_timestep(model, cfg)
    # Stiffest dry-friction constraint MuJoCo honours (time constant 2 dt) and impedance near
    # 1, so that a torque below the static level leaves the hub (almost) at rest.
    joint = spec.joint("slew")
    joint.solref_friction = [2.0 * model.opt.timestep, 1.0]
    joint.solimp_friction = FRICTION_SOLIMP
    model = spec.compile()
    _apply_timestep(model, cfg)
    return _resolve(spec, model, cfg, n, rigid_arm)


def _coverage_tendon(
    spec: mujoco.MjSpec, name: str, edges: np.ndarray, a_m: float, b_m: float
) -> None:
    """Fixed tendon: each bend hinge weighted by the share of its cell inside [a, b]."""
    tendon = spec.add_tendon(name=name)
    cover = np.clip(np.minimum(b_m, edges[1:]) - np.maximum(a_m, edges[:-1]), 0.0, None)
    cover /= np.diff(edges)
    for j in np.nonzero(cover > 0.0)[0]:
        tendon.wrap_joint(f"bend{j + 1}", float(cover[j]))


def _visual(body: mujoco.MjsBody, cfg: SlewingConfig, lo: float, hi: float, origin: float) -> None:
    b = cfg.beam
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * (hi - lo), 0.5 * b.thickness_m, 0.5 * b.height_m],
        pos=[0.5 * (lo + hi) - origin, 0.0, 0.0],
        contype=0,
        conaffinity=0,
        mass=0.0,
        rgba=[0.75, 0.75, 0.8, 1.0],
    )


def _apply_timestep(model: mujoco.MjModel, cfg: SlewingConfig) -> None:
    """Euler (joint damping implicit); dt = the file's, or chosen (:func:`auto_timestep_s`)."""
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.timestep = cfg.model.timestep_s or auto_timestep_s(model, cfg)


def euler_damped_limit_s(model: mujoco.MjModel) -> float:
    """Largest stable Euler step of the damped chain at rest.

    MuJoCo's Euler treats joint damping implicitly; per undamped mode (ω, modal damping
    rate c = φᵀDφ) it is stable iff (ω dt)² < 4 + 2 c dt, i.e. dt < (c + √(c² + 4ω²))/ω²
    (avc_mj.mj.integrator). The stiffness-proportional law makes the stiff modes heavily
    overdamped, so the limit tends to 4ζ/ω₁ instead of 2/ω_max.
    """
    import scipy.linalg

    K, M = stiffness_and_mass(model)
    w2, V = scipy.linalg.eigh(K, M)
    c = np.einsum("ij,i,ij->j", V, model.dof_damping, V)
    flexible = w2 > 0.0
    w2, c = w2[flexible], c[flexible]
    if not w2.size:
        return math.inf
    return float(np.min((c + np.sqrt(c**2 + 4.0 * w2)) / w2))


def auto_timestep_s(model: mujoco.MjModel, cfg: SlewingConfig) -> float:
    """dt = 1-2-5 floor of min(0.8 × damped Euler limit, ACCURACY_OMEGA_DT / ω_k).

    ω_k is the analytic clamped frequency of the highest mode the modal model keeps
    (``model.modes``, at least 1): the two models then resolve the same modes.
    """
    k = max(cfg.model.modes, 1)
    omega_k = float(analytic_omegas_rad_s(cfg, "clamped", k)[-1])
    limit = DEFAULT_SAFETY * euler_damped_limit_s(model)
    return nice_floor(min(limit, ACCURACY_OMEGA_DT / omega_k))


def chain_omega_max_rad_s(model: mujoco.MjModel) -> float:
    """Highest undamped frequency of the chain (joint springs, ``mj_fullM`` at qpos0)."""
    import scipy.linalg

    K, M = stiffness_and_mass(model)
    return float(math.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[-1]))


def _resolve(
    spec: mujoco.MjSpec, model: mujoco.MjModel, cfg: SlewingConfig, n: int, rigid_arm: bool
) -> SlewModel:
    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def sadr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])

    def aid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    bends = [] if rigid_arm else [jid(f"bend{j + 1}") for j in range(n)]
    return SlewModel(
        spec=spec,
        model=model,
        cfg=cfg,
        segments=n,
        hub_qpos_adr=int(model.jnt_qposadr[jid("slew")]),
        hub_dof_adr=int(model.jnt_dofadr[jid("slew")]),
        bend_qpos_adr=np.array([model.jnt_qposadr[j] for j in bends], dtype=int),
        bend_dof_adr=np.array([model.jnt_dofadr[j] for j in bends], dtype=int),
        motor_actuator_id=aid("motor"),
        piezo_actuator_ids=np.array(
            [] if rigid_arm else [aid(f"act{i + 1}") for i in range(cfg.actuators.count)], dtype=int
        ),
        sensor_adr=np.array(
            [] if rigid_arm else [sadr(f"sen{i + 1}") for i in range(cfg.sensors.count)], dtype=int
        ),
        tip_los_adr=sadr("tip_los") + 1,
        tip_site_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tip"),
        segment_body_ids=np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"seg{j + 1}") for j in range(n)]
        ),
        sensor_v_per_rad=sensor_volts_per_slope(cfg),
    )


def joint_modes_rad_s(sm: SlewModel, hub: str) -> np.ndarray:
    """Flexible natural frequencies of the chain (rad/s): hub ``clamped`` or ``free``.

    Clamped: the hub's row and column removed. Free: all joints (the armature r² J_m is in
    ``mj_fullM``), the rigid slew (ω = 0) dropped.
    """
    import scipy.linalg

    K, M = stiffness_and_mass(sm.model)
    keep = np.arange(sm.model.nv)
    if hub == "clamped":
        keep = keep[keep != sm.hub_dof_adr]
    elif hub != "free":
        raise ArgumentError("hub", hub, "one of ('clamped', 'free')")
    w2 = scipy.linalg.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    w2 = w2[1:] if hub == "free" else w2
    return np.sqrt(np.clip(w2, 0.0, None))
