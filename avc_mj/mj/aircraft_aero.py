"""Nonlinear strip aerodynamics of the MuJoCo aircraft, from a ``mjcb_passive`` callback.

Strips: every wing segment body and the wing-root stubs (span [0, ds/2]) of both wings,
and the tail strips on the fuselage body (:func:`avc_mj.physics.flight.surface_strips`).
Each call, per strip: the deformed section frame from the body's ``xmat`` (chord axis
towards the leading edge, normal), the world velocity of its rate point from the body's
``cvel`` (rigid-body translation and rotation and the hinge rates included), minus the
wind (a vertical gust ``w_gust``, uniform over the aircraft, read from its zero-gear
actuator like the control surfaces); the loads from
:func:`avc_mj.physics.flight.strip_forces` (angle of attack from the relative wind in
the section's own frame, lift normal to it, drag along it, no small angles); and
``mj_applyFT`` of the force at the a.c. and the couple onto ``qfrc_passive`` (the full
Jacobian transpose of the tree). Register it with
:func:`avc_mj.mj.callbacks.installed`. A lag-state (unsteady) theory plugs in by
replacing :meth:`AircraftAero.apply`'s call to ``strip_forces``.
"""

from __future__ import annotations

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
        m = self.ac.model
        qfrc = d.qfrc_passive
        for k in range(t.n):
            mujoco.mj_applyFT(m, d, F[k], tau[k], pac[k], int(b[k]), qfrc)
