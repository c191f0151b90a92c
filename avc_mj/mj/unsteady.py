"""The MuJoCo wing for unsteady strip theory: lag-state actuator, gust input, apparent mass.

:func:`add_lag_states` edits a copy of a built wing's ``MjSpec`` (after
:func:`avc_mj.mj.build.build_wing`, which stays the quasi-steady builder) and recompiles it:

- a ``general`` actuator :data:`~avc_mj.mj.aero_callback.LAG_ACTUATOR` with
  ``dyntype="user"``, zero gain and bias, ``actdim`` = strips × (Wagner + Küssner terms):
  its activations are the lag and gust states, integrated by ``mj_step`` and differentiated
  by ``mjd_transitionFD``; their derivatives come from the fused kernel of
  :class:`~avc_mj.mj.aero_callback.UnsteadyAeroCallback` in ``mjcb_act_dyn``;
- a stateless zero-gain actuator :data:`~avc_mj.mj.aero_callback.GUST_ACTUATOR` whose
  ``ctrl`` is a gust velocity (m/s): the linearised model's gust input column;
- the apparent mass of each strip (:meth:`UnsteadyStripModel.added_body`) added to the
  segment body's inertia: exact for flap and twist; MuJoCo's body mass is isotropic, so on
  a wing with lag hinges it also adds chordwise mass (docs/aerodynamics.md);
- the time step lowered, if needed, so that (fastest lag rate) × dt <= :data:`LAG_RATE_DT`
  (the activations are integrated explicitly).
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from avc_mj.config.aero import AeroParams
from avc_mj.mj.aero_callback import GUST_ACTUATOR, LAG_ACTUATOR
from avc_mj.mj.build import TRIANGLE_MARGIN, WingModel
from avc_mj.physics.sections import WingSections
from avc_mj.physics.unsteady import UnsteadyStripModel

#: Largest (fastest lag rate) × dt of the explicitly integrated lag states
#: (UNSTEADY_AERO.md: the Euler error per step of a state with rate r is (r dt)^2 / 2).
LAG_RATE_DT = 0.01


def _strip_model(wm: WingModel, params: AeroParams) -> UnsteadyStripModel:
    lo, hi = wm.strip_bounds_m
    sections = wm.sections if wm.sections is not None else WingSections(wm.wing)
    props = sections.arrays(0.5 * (lo + hi))
    return UnsteadyStripModel(
        replace(params, aileron=None), props["chord_m"], props["elastic_axis_chord"]
    )


def lag_timestep_limit_s(wm: WingModel, params: AeroParams) -> float:
    """Largest time step for the lag states at ``params.speed_m_s`` (inf at V = 0)."""
    strips = _strip_model(wm, params)
    fastest = float(np.max(strips.rate_per_s)) * max(
        float(strips.lag_rate.max()), float(strips.gust_rate.max())
    )
    return np.inf if fastest == 0.0 else LAG_RATE_DT / fastest


def _add_apparent_mass(spec: mujoco.MjSpec, wm: WingModel, strips: UnsteadyStripModel) -> None:
    """Add each strip's added body to its segment (mass, centre, inertia in the body frame)."""
    m = wm.model
    lo, hi = wm.strip_bounds_m
    body = strips.added_body()
    for k, b in enumerate(wm.segment_body_ids):
        ell = float(hi[k] - lo[k])
        m_a = float(body.mass_kg_m[k]) * ell
        if m_a == 0.0:
            continue
        mass0 = float(m.body_mass[b])
        com0 = m.body_ipos[b].copy()
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.body_iquat[b])
        rot = rot.reshape(3, 3)
        inertia0 = rot @ np.diag(m.body_inertia[b]) @ rot.T
        # the added strip: centre at the mid-chord, span centre of the strip
        com_a = np.array([float(body.offset_m[k]), -(0.5 * (lo[k] + hi[k]) - wm.hinge_s_m[k]), 0.0])
        span_part = m_a * ell**2 / 12.0
        chord_part = float(body.inertia_kg_m[k]) * ell
        inertia_a = np.diag(
            [span_part, chord_part, (span_part + chord_part) * (1 - TRIANGLE_MARGIN)]
        )
        mass = mass0 + m_a
        com = (mass0 * com0 + m_a * com_a) / mass
        total = np.zeros((3, 3))
        for mi, ci, ii in ((mass0, com0, inertia0), (m_a, com_a, inertia_a)):
            dvec = ci - com
            total += ii + mi * (dvec @ dvec * np.eye(3) - np.outer(dvec, dvec))
        sb = spec.body(m.body(b).name)
        sb.mass = mass
        sb.ipos = com
        sb.iquat = [1.0, 0.0, 0.0, 0.0]
        sb.inertia = [0.0, 0.0, 0.0]
        sb.fullinertia = [
            total[0, 0],
            total[1, 1],
            total[2, 2],
            total[0, 1],
            total[0, 2],
            total[1, 2],
        ]
        sb.explicitinertial = True


def add_lag_states(wm: WingModel, params: AeroParams) -> WingModel:
    """A copy of ``wm`` with the lag actuator, the gust input and the apparent mass.

    Parameters
    ----------
    wm : WingModel
        A wing from :func:`~avc_mj.mj.build.build_wing` (not modified).
    params : AeroParams
        The flight condition: its density sets the apparent mass, its speed the time-step
        bound (a later speed change needs no rebuild, but a faster one may need a smaller
        step: :func:`lag_timestep_limit_s`).

    Returns
    -------
    WingModel
        Same indices (the actuators are appended); ``model`` and ``spec`` are new.
    """
    strips = _strip_model(wm, params)
    spec = wm.spec.copy()
    target = wm.prefix + "twist1"
    lag = spec.add_actuator(name=wm.prefix + LAG_ACTUATOR, target=target)
    lag.trntype = mujoco.mjtTrn.mjTRN_JOINT
    lag.dyntype = mujoco.mjtDyn.mjDYN_USER
    lag.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    lag.biastype = mujoco.mjtBias.mjBIAS_NONE
    lag.gainprm = np.zeros(10)
    lag.actdim = (strips.n_lag + strips.n_gust) * wm.segments
    lag.actlimited = mujoco.mjtLimited.mjLIMITED_FALSE
    lag.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    gust = spec.add_actuator(name=wm.prefix + GUST_ACTUATOR, target=target)
    gust.trntype = mujoco.mjtTrn.mjTRN_JOINT
    gust.dyntype = mujoco.mjtDyn.mjDYN_NONE
    gust.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    gust.gainprm = np.zeros(10)
    gust.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    _add_apparent_mass(spec, wm, strips)
    limit = lag_timestep_limit_s(wm, params)
    if spec.option.timestep > limit:
        spec.option.timestep = limit
    model = spec.compile()
    return replace(wm, spec=spec, model=model)
