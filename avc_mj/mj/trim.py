"""Static aeroelastic equilibrium (trim deflection) of the MuJoCo wing.

The thesis splits the motion into a zero-order (steady) part and a first-order perturbation
(Sections 3.5, 4.1); for the clamped half-wing the zero-order part is the static deflection
under the steady strip loads (incidence, c_l0, c_m0, aileron). :func:`static_equilibrium`
solves K α = Q_aero(α) by Newton's method with a finite-difference Jacobian of the callback
(the loads are affine up to the chain's geometry), so a run can start from trim and its
response is the perturbation.
"""

from __future__ import annotations

import mujoco
import numpy as np

from avc_mj.core.errors import AvcMjError
from avc_mj.mj.aero_callback import AeroCallback
from avc_mj.mj.integrator import stiffness_and_mass


def aero_generalized_forces(cb: AeroCallback, m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """Generalized aerodynamic forces alone (qfrc_passive is left as it was) at ``d``."""
    mujoco.mj_forward(m, d)
    base = d.qfrc_passive.copy()
    cb.apply(d)
    out = d.qfrc_passive - base
    d.qfrc_passive[:] = base
    return out


def static_equilibrium(
    cb: AeroCallback, *, tol_rad: float = 1e-12, max_iter: int = 20, step_rad: float = 1e-7
) -> np.ndarray:
    """Hinge angles where the joint springs balance the steady strip loads.

    Parameters
    ----------
    cb : AeroCallback
        The callback of the wing (its gust is not used: the gust is zero at trim).
    tol_rad : float
        Newton stops when the largest angle update is below this.
    step_rad : float
        Finite-difference step of the Jacobian (numerical, not physical).
    """
    wm = cb.wm
    m = wm.model
    d = mujoco.MjData(m)
    gust, cb.gust = cb.gust, None
    K, _ = stiffness_and_mass(m)
    alpha = np.zeros(m.nv)
    try:
        for _ in range(max_iter):
            d.qpos[:] = alpha
            q0 = aero_generalized_forces(cb, m, d)
            J = np.empty((m.nv, m.nv))
            for i in range(m.nv):
                d.qpos[:] = alpha
                d.qpos[i] += step_rad
                J[:, i] = (aero_generalized_forces(cb, m, d) - q0) / step_rad
            step = np.linalg.solve(K - J, q0 - K @ alpha)
            alpha = alpha + step
            if np.abs(step).max() < tol_rad:
                return alpha
    finally:
        cb.gust = gust
    raise AvcMjError(
        f"no static aeroelastic equilibrium for '{wm.wing.name}' after {max_iter} Newton "
        f"steps (last update {np.abs(step).max():.3g} rad): above divergence speed?"
    )
