"""Nonlinear strip aerodynamics of the MuJoCo aircraft, from a ``mjcb_passive`` callback.

Strips: every wing segment body and the wing-root stubs (span [0, ds/2]) of both wings,
and the tail strips on the fuselage body (:func:`avc_mj.physics.flight.surface_strips`).
Each call, per strip: the deformed section frame from the body's ``xmat`` (chord axis
towards the leading edge, normal), the world velocity of its rate point from the body's
``cvel`` (rigid-body translation and rotation and the hinge rates included), minus the
wind (a vertical gust ``w_gust``, uniform over the aircraft, read from its zero-gear
actuator like the control surfaces); the loads from
:func:`avc_mj.physics.flight.strip_forces` (angle of attack from the relative wind in
the section's own frame, lift normal to it, drag along it, no small angles); the
resultant on each body (forces summed, couples plus the moments of the forces about the
body's centre of mass) is written to ``xfrc_applied``, which MuJoCo maps through the full
Jacobian transpose of the tree in the same step (``mj_xfrcAccumulate``, after the passive
forces; equal to ``mj_applyFT`` per strip to round-off, docs MUJOCO_4 "Strip-theory
forces"), so ``mj_rnePostConstraint``'s interaction forces ``cfrc_int`` see the air
loads (the root loads of :mod:`avc_mj.analysis.aircraft_loads`). Register it with
:func:`avc_mj.mj.callbacks.installed`. A lag-state (unsteady) theory plugs in by
replacing :meth:`AircraftAero.apply`'s call to ``strip_forces``.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from avc_mj.mj.aircraft import SIDES, AircraftMJ
from avc_mj.physics import flight


class AircraftAero:
    """Strip loads for one :class:`AircraftMJ` (see the module docstring)."""

    def __init__(self, ac: AircraftMJ) -> None:
        self.ac = self.wm = ac
        m = ac.model
        self._address = m._address
        cfg = ac.config
        self.rho_kg_m3 = cfg.flight.rho_kg_m3
        ds = cfg.wing.span_m / cfg.model.segments
        tables, bodies = [], []
        for side, sign in SIDES:
            sy = -sign
            hinge = ac.strip_lo_m  # hinge j at the lower edge of strip j (body origin)
            centre = 0.5 * (ac.strip_lo_m + ac.strip_hi_m)
            pts = np.column_stack([0 * centre, sy * (centre - hinge), 0 * centre])
            tables.append(flight.wing_strip_table(cfg, ac.strip_lo_m, ac.strip_hi_m, sign, pts))
            bodies += list(ac.segment_bodies[side])
            stub = flight.wing_strip_table(
                cfg, np.array([0.0]), np.array([0.5 * ds]), sign, np.array([[0, sy * ds / 4, 0]])
            )
            tables.append(stub)
            bodies.append(ac.stub_bodies[side])
        for surface in (cfg.horizontal_tail, cfg.vertical_tail):
            t = flight.surface_strips(surface)
            tables.append(t)
            bodies += [ac.body_id] * t.n
        self.table = flight.StripTable.concatenate(tables)
        self.bodies = np.array(bodies, dtype=int)
        self.root_body = int(m.body_rootid[ac.body_id])
        self._ctrl = [ac.control_actuators[k] for k in ("elevator", "aileron", "rudder")]
        self._gust = ac.control_actuators["w_gust"]
        self.last_alpha_rad = np.zeros(self.table.n)
        #: World-frame wind at each strip (m/s), set by the caller (zero: still air).
        self.wind_m_s = np.zeros((self.table.n, 3))
        #: Optional ``wind_field(t_s, rate_points_world_m) -> (n, 3)`` wind (m/s), a gust
        #: field the aircraft flies through (:mod:`avc_mj.mj.aircraft_sim`).
        self.wind_field: Callable[[float, np.ndarray], np.ndarray] | None = None
        #: Air force (N) of each strip at its a.c., world frame, from the last call.
        self.last_force_n = np.zeros((self.table.n, 3))
        self._unique_bodies, self._body_slot = np.unique(self.bodies, return_inverse=True)

    def apply(self, d: mujoco.MjData) -> None:
        """Add the strip loads' generalized forces of the current state to ``qfrc_passive``."""
        t, b = self.table, self.bodies
        R = d.xmat[b].reshape(-1, 3, 3)
        p = d.xpos[b] + np.einsum("kij,kj->ki", R, t.point_m)
        xs = np.einsum("kij,kj->ki", R, t.chord_axis)
        ns = np.einsum("kij,kj->ki", R, t.normal_axis)
        cvel = d.cvel[b]
        pr = p - t.rate_aft_m[:, None] * xs
        v = cvel[:, 3:] + np.cross(cvel[:, :3], pr - d.subtree_com[self.root_body])
        v[:, 2] -= d.ctrl[self._gust]
        v -= self.wind_m_s
        if self.wind_field is not None:
            v -= self.wind_field(d.time, pr)
        delta = flight.strip_deflections(t, d.ctrl[self._ctrl])
        alpha, fc, fn, mo = flight.strip_forces(
            np.sum(v * xs, axis=1),
            np.sum(v * ns, axis=1),
            self.rho_kg_m3,
            t.chord_m,
            t.lift_slope_per_rad,
            t.cl0,
            t.cd0,
            t.cm0,
            delta,
            t.dcl_per_rad,
            t.dcm_per_rad,
            t.dcd_per_rad,
        )
        self.last_alpha_rad[:] = alpha
        F = (fc[:, None] * xs + fn[:, None] * ns) * t.width_m[:, None]
        tau = (mo * t.width_m)[:, None] * np.cross(xs, ns)
        pac = p + t.ac_fwd_m[:, None] * xs
        self.last_force_n[:] = F
        ub, slot = self._unique_bodies, self._body_slot
        tau = tau + np.cross(pac - d.xipos[b], F)
        f_b = np.zeros((len(ub), 3))
        t_b = np.zeros((len(ub), 3))
        np.add.at(f_b, slot, F)
        np.add.at(t_b, slot, tau)
        d.xfrc_applied[ub, :3] = f_b
        d.xfrc_applied[ub, 3:] = t_b
