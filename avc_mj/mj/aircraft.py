"""The MuJoCo aircraft, composed with MjSpec: a free body (payload, boom, tails, the two
wing-root half segments) carrying the right half-wing chain and its mirror image.

Body ``fuselage`` (frame = body axes: x forward, y left, z up, origin at the wing root on
the elastic axis) has a free joint ``root`` (or none: ``free=False`` holds it fixed). Its
children, welded: ``boom``, ``htail``, ``vtail`` (the rigid parts of
:func:`avc_mj.physics.flight.rigid_part_masses`) and ``right_stub``/``left_stub`` (the
wing span [0, ds/2] that the clamped wing leaves in the world). The wings are attached
with :func:`avc_mj.mj.build.attach_wing` (prefixes ``right_``/``left_``; the left one
``mirror=True``). ``rigid=True`` deletes the wings' hinges, tendons, actuators and sensors:
the same segments welded to the body (rigid wings of the same mass).

Actuators: ``thrust`` (a motor on site ``thrust``, along body x, N), then ``elevator``,
``aileron``, ``rudder`` (rad) and ``w_gust`` (m/s, vertical) with zero gear: they move
nothing themselves; the aerodynamic callback (:mod:`avc_mj.mj.aircraft_aero`) reads them,
so ``mjd_transitionFD`` differentiates the air loads with respect to them. Then each
wing's patch motors. With ``unsteady=True`` (``[aero] theory = "unsteady"``) one more
actuator, :data:`LAG_ACTUATOR`: a ``general`` actuator with ``dyntype="user"`` and zero
gain whose activations are the lag states of every strip (Wagner and Küssner terms,
:class:`avc_mj.physics.unsteady.AngleLag`), integrated by ``mj_step`` and differentiated by
``mjd_transitionFD``; the time step is lowered, if needed, so that (fastest lag rate) × dt
≤ :data:`avc_mj.mj.unsteady.LAG_RATE_DT`.
"""

from __future__ import annotations

import types
from dataclasses import dataclass, field

import mujoco
import numpy as np

from avc_mj.config.aircraft import AircraftConfig
from avc_mj.controllers import signals as sig
from avc_mj.mj.build import (
    TRIANGLE_MARGIN,
    WingModel,
    _body_inertial,
    _mirrored,
    attach_wing,
    wing_model_in,
)
from avc_mj.mj.integrator import MJ_INTEGRATORS, apply_timestep
from avc_mj.mj.unsteady import LAG_RATE_DT
from avc_mj.physics.flight import (
    StripTable,
    combine_masses,
    rigid_part_masses,
    surface_strips,
    wing_strip_table,
)
from avc_mj.physics.sections import WingSections
from avc_mj.physics.unsteady import AngleLag, apparent_mass

#: Time step of a model without hinges (rigid wings). Numerical, not physical: nothing is
#: stiff, the flight-dynamic time scales are ≥ 0.1 s, and the linearisation inverts the
#: Euler step exactly at any step (avc_mj.mj.linearize).
RIGID_TIMESTEP_S = 1e-3

#: The control inputs of the callback, in actuator order after ``thrust``.
CONTROL_INPUTS = (sig.ELEVATOR, sig.AILERON, sig.RUDDER, sig.GUST)

SIDES = (("right", 1), ("left", -1))

#: Name of the lag-state actuator of an unsteady aircraft.
LAG_ACTUATOR = "aero_lag"

#: Distance (m) of the world sites that point the apparent-mass tendons along each strip's
#: normal. Numerical: a spatial tendon's direction turns by (distance flown) / this, 1e-10
#: rad after 100 m of flight, and its armature's centripetal bias is m V^2 / this (1e-10 N).
FAR_SITE_M = 1e12


def strip_count(cfg: AircraftConfig) -> int:
    """Strips of the MuJoCo aircraft's aerodynamics: per side the segments and the root stub,
    then the horizontal and vertical tail strips (:mod:`avc_mj.mj.aircraft_aero`)."""
    return 2 * (cfg.model.segments + 1) + cfg.horizontal_tail.strips + cfg.vertical_tail.strips


def aero_strips(
    cfg: AircraftConfig, strip_lo_m: np.ndarray, strip_hi_m: np.ndarray
) -> tuple[StripTable, list[str]]:
    """The strips of the aerodynamics and the names of the bodies that carry them: per side
    the segments (points relative to each segment's hinge) and the root stub, then the
    horizontal and vertical tail strips on the fuselage."""
    ds = cfg.wing.span_m / cfg.model.segments
    tables, bodies = [], []
    for side, sign in SIDES:
        sy = -sign
        centre = 0.5 * (strip_lo_m + strip_hi_m)
        # hinge j at the lower edge of strip j (the segment body's origin)
        pts = np.column_stack([0 * centre, sy * (centre - strip_lo_m), 0 * centre])
        tables.append(wing_strip_table(cfg, strip_lo_m, strip_hi_m, sign, pts))
        bodies += [f"{side}_seg{j + 1}" for j in range(len(centre))]
        stub = wing_strip_table(
            cfg, np.array([0.0]), np.array([0.5 * ds]), sign, np.array([[0, sy * ds / 4, 0]])
        )
        tables.append(stub)
        bodies.append(f"{side}_stub")
    for surface in (cfg.horizontal_tail, cfg.vertical_tail):
        t = surface_strips(surface)
        tables.append(t)
        bodies += ["fuselage"] * t.n
    return StripTable.concatenate(tables), bodies


def lag_timestep_limit_s(cfg: AircraftConfig, lag: AngleLag | None = None) -> float:
    """Largest step for the explicitly integrated lag states at the flight speed: the
    fastest rate is V/b of the narrowest strip times the largest β or γ."""
    lag = AngleLag.of() if lag is None else lag
    chords = [sec.chord_m for sec in cfg.wing.structure.sections]
    b = 0.5 * min(min(chords), cfg.horizontal_tail.chord_m, cfg.vertical_tail.chord_m)
    fastest = cfg.flight.speed_m_s / b * max(float(lag.lag_rate.max()), float(lag.gust_rate.max()))
    return np.inf if fastest == 0.0 else LAG_RATE_DT / fastest


@dataclass
class AircraftMJ:
    """A compiled MuJoCo aircraft and the indices of its parts."""

    config: AircraftConfig
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    rigid: bool
    free: bool
    body_id: int
    wings: dict[str, WingModel | None]
    segment_bodies: dict[str, np.ndarray]
    stub_bodies: dict[str, int]
    strip_lo_m: np.ndarray
    strip_hi_m: np.ndarray
    thrust_actuator: int
    control_actuators: dict[str, int]
    patch_actuators: list[int] = field(default_factory=list)
    #: The lag-state actuator (unsteady theory), -1 without.
    lag_actuator: int = -1
    #: Apparent-mass tendons (unsteady theory), one row each: strip site, world site, body,
    #: and the strip normal in the body frame (columns 3:6) (:func:`set_added_mass_directions`).
    added_mass: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))

    @property
    def unsteady(self) -> bool:
        return self.lag_actuator >= 0

    @property
    def wing(self) -> types.SimpleNamespace:
        """For messages of :func:`avc_mj.mj.callbacks.installed`."""
        return types.SimpleNamespace(name=self.config.name)

    @property
    def free_qpos_adr(self) -> int:
        return int(self.model.jnt_qposadr[0]) if self.free else -1

    @property
    def wing_dofs(self) -> np.ndarray:
        """Dof indices of both wings' hinges (empty for rigid wings)."""
        return np.arange(6 if self.free else 0, self.model.nv)

    def input_names(self) -> list[str]:
        """Actuator order: thrust, elevator, aileron, rudder, w_gust, V[0..] (right, left)."""
        return [sig.THRUST, *CONTROL_INPUTS] + sig.family(sig.VOLTAGE, len(self.patch_actuators))

    def input_actuators(self) -> list[int]:
        acts = [self.thrust_actuator] + [self.control_actuators[k] for k in CONTROL_INPUTS]
        return acts + list(self.patch_actuators)


def _zero_gear_motor(spec: mujoco.MjSpec, name: str, site: str, gear: list[float]) -> None:
    act = spec.add_actuator(name=name, target=site)
    act.trntype = mujoco.mjtTrn.mjTRN_SITE
    act.set_to_motor()
    act.gear = gear
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def build_aircraft(
    cfg: AircraftConfig,
    *,
    rigid: bool = False,
    free: bool = True,
    gravity: bool = True,
    unsteady: bool = False,
) -> AircraftMJ:
    """Compose and compile the MuJoCo aircraft (module docstring).

    Parameters
    ----------
    cfg : AircraftConfig
        The aircraft (``cfg.model.segments`` segments per half-wing).
    rigid : bool
        Rigid wings of the same mass (no hinges).
    free : bool
        False: no free joint (the body held fixed; for the clamped-wing check).
    gravity : bool
        False: no gravity (in vacuo checks).
    unsteady : bool
        Add the lag-state actuator (module docstring) for the unsteady theory.
    """
    n = cfg.model.segments
    wing = cfg.wing
    spec = mujoco.MjSpec()
    spec.modelname = cfg.name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.gravity = [0.0, 0.0, -(cfg.flight.gravity_m_s2 if gravity else 0.0)]
    fus = spec.worldbody.add_body(name="fuselage", pos=[0.0, 0.0, 0.0])
    if free:
        fus.add_freejoint(name="root")
    parts = rigid_part_masses(cfg)
    names = ["payload", "boom", "htail", "vtail"]
    (pm, pc, pi), rest = parts[0], parts[1:]
    fus.mass, fus.ipos, fus.inertia, fus.explicitinertial = pm, pc, np.diag(pi), True
    for name, (m, c, inertia) in zip(names[1:], rest, strict=True):
        if m <= 0.0:
            continue
        child = fus.add_body(name=name, pos=c)
        diag = np.diag(inertia).copy()
        if np.all(diag > 0.0):  # a thin plate, I_n = I_a + I_b: strict by round-off
            diag[np.argmax(diag)] *= 1.0 - TRIANGLE_MARGIN
        child.ipos = [0.0, 0.0, 0.0]
        child.mass, child.inertia, child.explicitinertial = m, diag, True
    sections = WingSections(wing)
    ds = wing.span_m / n
    for side, sign in SIDES:
        m, com, inertia = _body_inertial(sections, 0.0, 0.5 * ds, 0.0)
        if sign < 0:
            com, inertia = _mirrored(com, inertia)
        stub = fus.add_body(name=f"{side}_stub", pos=[0.0, 0.0, 0.0])
        stub.mass, stub.ipos, stub.explicitinertial = m, com, True
        stub.fullinertia = [*np.diag(inertia), inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    fus.add_site(name="thrust", pos=[cfg.thrust_x_m, 0.0, cfg.thrust_z_m])
    _zero_gear_motor(spec, sig.THRUST, "thrust", [1.0, 0, 0, 0, 0, 0])
    for name in CONTROL_INPUTS:
        _zero_gear_motor(spec, name, "thrust", [0.0] * 6)
    attached = {
        side: attach_wing(fus, wing, n, prefix=f"{side}_", mirror=sign < 0) for side, sign in SIDES
    }
    if rigid:
        _weld_wings(spec)
    if rigid:
        spec.option.timestep = RIGID_TIMESTEP_S
        spec.option.integrator = MJ_INTEGRATORS["euler"]
    else:
        apply_timestep(spec, wing)
    if unsteady:
        lag = AngleLag.of()
        act = spec.add_actuator(name=LAG_ACTUATOR, target="thrust")
        act.trntype = mujoco.mjtTrn.mjTRN_SITE
        act.gear = [0.0] * 6
        act.dyntype = mujoco.mjtDyn.mjDYN_USER
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.gainprm = np.zeros(10)
        act.actdim = lag.n_terms * strip_count(cfg)
        act.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        spec.option.timestep = min(spec.option.timestep, lag_timestep_limit_s(cfg, lag))
    nodes = ds * np.arange(1, n + 1)
    strip_lo, strip_hi = nodes - 0.5 * ds, np.minimum(nodes + 0.5 * ds, wing.span_m)
    if unsteady:
        _add_apparent_mass(spec, cfg, strip_lo, strip_hi)
    model = spec.compile()

    def bid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)

    def aid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    wings: dict[str, WingModel | None] = {}
    segs: dict[str, np.ndarray] = {}
    patches: list[int] = []
    for side, _ in SIDES:
        segs[side] = np.array([bid(f"{side}_seg{j + 1}") for j in range(n)])
        wings[side] = None if rigid else wing_model_in(spec, model, attached[side])
        if wings[side] is not None:
            patches += list(wings[side].patch_actuator_ids)
    added = np.zeros((0, 6))
    if unsteady:
        table, names = aero_strips(cfg, strip_lo, strip_hi)
        rows = []
        for k, name in enumerate(names):
            for j in range(2):
                rows.append(
                    [
                        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"am{k}_{j}"),
                        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"am{k}_{j}_far"),
                        bid(name),
                        *table.normal_axis[k],
                    ]
                )
        added = np.array(rows, dtype=float)
    out = AircraftMJ(
        config=cfg,
        spec=spec,
        model=model,
        rigid=rigid,
        free=free,
        body_id=bid("fuselage"),
        wings=wings,
        segment_bodies=segs,
        stub_bodies={side: bid(f"{side}_stub") for side, _ in SIDES},
        strip_lo_m=strip_lo,
        strip_hi_m=strip_hi,
        thrust_actuator=aid(sig.THRUST),
        control_actuators={k: aid(k) for k in CONTROL_INPUTS},
        patch_actuators=patches,
        lag_actuator=aid(LAG_ACTUATOR) if unsteady else -1,
        added_mass=added,
    )
    if unsteady:
        set_added_mass_directions(out, model.qpos0)
    return out


def _add_apparent_mass(
    spec: mujoco.MjSpec, cfg: AircraftConfig, strip_lo: np.ndarray, strip_hi: np.ndarray
) -> None:
    """The apparent mass of every strip (:func:`avc_mj.physics.unsteady.apparent_mass`) as the
    armature of two spatial tendons, each from a site on the strip's body to a far world site
    along the strip's normal: their length rates are the normal velocities of two points
    ``b / (2√2)`` ahead of and behind the mid-chord, each carrying half the mass, which gives
    the added mass pi rho b^2 in the section-normal translation of the mid-chord and the
    pitch inertia pi rho b^4 / 8 about it, and none along the chord or the span (a body mass
    would add it there too: MuJoCo's body mass is isotropic). No weight (armature)."""
    table, names = aero_strips(cfg, strip_lo, strip_hi)
    body = apparent_mass(cfg.flight.rho_kg_m3, 0.5 * table.chord_m, table.mid_fwd_m)
    r = 0.5 * table.chord_m / np.sqrt(8.0)
    for k, name in enumerate(names):
        half = 0.5 * float(body.mass_kg_m[k] * table.width_m[k])
        if half <= 0.0:
            continue
        sb = spec.body(name)
        for j, sign in enumerate((1.0, -1.0)):
            local = table.point_m[k] + (table.mid_fwd_m[k] + sign * r[k]) * table.chord_axis[k]
            sb.add_site(name=f"am{k}_{j}", pos=local, size=[1e-3, 0, 0])
            spec.worldbody.add_site(name=f"am{k}_{j}_far", pos=[0.0, 0.0, FAR_SITE_M])
            tendon = spec.add_tendon(name=f"am{k}_{j}")
            tendon.wrap_site(f"am{k}_{j}")
            tendon.wrap_site(f"am{k}_{j}_far")
            tendon.armature = half


def set_added_mass_directions(ac: AircraftMJ, qpos: np.ndarray) -> None:
    """Point the apparent-mass tendons along the strips' normals at ``qpos`` (the world sites
    moved to :data:`FAR_SITE_M` along each normal; model parameters, changed in place). A
    linearisation about that state is then exact (at rest ∂M/∂q does not enter); a run keeps
    the directions of its start (the deformation changes them to second order)."""
    m = ac.model
    if not len(ac.added_mass):
        return
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    for row in ac.added_mass:
        s, far, b = int(row[0]), int(row[1]), int(row[2])
        normal = d.xmat[b].reshape(3, 3) @ row[3:6]
        m.site_pos[far] = d.site_xpos[s] + FAR_SITE_M * normal


def _weld_wings(spec: mujoco.MjSpec) -> None:
    """Delete the wings' hinges and everything that refers to them (rigid wings)."""
    prefixes = tuple(f"{side}_" for side, _ in SIDES)
    for group in (spec.sensors, spec.actuators, spec.tendons, spec.joints):
        for element in list(group):
            if element.name.startswith(prefixes):
                spec.delete(element)


def mass_properties(ac: AircraftMJ) -> tuple[float, np.ndarray, np.ndarray]:
    """Total mass, centre of mass and inertia tensor about it (body axes), from the compiled
    model's bodies at qpos0 (``xipos``, ``ximat``, ``body_inertia``)."""
    m = ac.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    parts = []
    for b in range(1, m.nbody):
        r = d.ximat[b].reshape(3, 3)
        parts.append(
            (float(m.body_mass[b]), d.xipos[b].copy(), r @ np.diag(m.body_inertia[b]) @ r.T)
        )
    return combine_masses(parts)
