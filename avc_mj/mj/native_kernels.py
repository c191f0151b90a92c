"""The compiled strip kernel of the unsteady theory (lag states in ``act``).

One kernel for every entry: :class:`~avc_mj.mj.unsteady_callback.UnsteadyAeroCallback`
calls it from Python (``mjcb_act_dyn`` through the dispatcher, trim, linearisation) and the
native hook of :mod:`avc_mj.mj.native_callback` from compiled code. The same function runs
interpreted as the tests' reference (``_unsteady_kernel_python``).
"""

from __future__ import annotations

import math

import numpy as np

from avc_mj.mj.aero_callback import _HAVE_NUMBA, hinge_forces, strip_kinematics

if _HAVE_NUMBA:
    import numba

#: Rows of the unsteady coefficient table ``table`` (per strip, per unit span), followed by
#: two rows per lag term (lift per state lc A_i β_i, β_i) and three per gust term
#: (lc B_j γ_j, γ_j, and 1 where the term is integrated exactly for a held gust, else 0:
#: :data:`avc_mj.mj.unsteady_callback.EXACT_GUST_RATE`).
_U_ROWS = (
    "offset",  # strip centre − hinge along the span, m
    "width",  # strip width, m
    "factor",  # spanwise gust factor f(s)
    "L0",  # constant lift (incidence, c_l0, aileron)
    "LQ",  # lift per unit downwash Q, direct part: A0 lc
    "Lnc",  # non-circulatory lift per twist rate
    "M0",  # constant moment
    "arm",  # circulatory lift's arm about the EA
    "Mnc",  # non-circulatory moment per twist rate
    "D0",  # drag
    "Qth",  # Q per twist (V)
    "Qthd",  # Q per twist rate (x_p - x_ea)
    "Qwd",  # Q per plunge rate (-1)
    "rate",  # V / b
    "Fw",  # upward force cancelling the apparent mass's weight (N/m)
    "xw",  # its point: the mid-chord, ahead of the EA (m)
)
_N_FIXED = len(_U_ROWS)


def _unsteady_kernel(
    gust_fn_w: float,
    xpos: np.ndarray,
    xmat: np.ndarray,
    cvel: np.ndarray,
    com: np.ndarray,
    ints: np.ndarray,
    joints: np.ndarray,
    table: np.ndarray,
    act: np.ndarray,
    act_dot: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    qfrc: np.ndarray,
    spring: np.ndarray,
    damper: np.ndarray,
    ctrl: np.ndarray,
    dt: float,
    rebuild: bool,
    state: np.ndarray,
    sums: np.ndarray,
) -> None:
    """Strip loads with lag states: act_dot and the generalized forces (loops: numba).

    ``ints``: [n_lag, n_gust, act address, gust actuator id, body ids...]; ``joints`` (3, nj):
    joint ids, strip slots, dof addresses; ``table``: :data:`_U_ROWS` then the lag and gust
    rows. Activations are term-major (x_w1 of every strip, x_w2, ..., x_g1, ...). The gust
    is ``gust_fn_w`` plus the gust actuator's ``ctrl``. A gust term flagged exact gets the
    derivative that makes one explicit step of ``dt`` (the model's time step) the exact
    update for the gust held over the step, x⁺ = x e^{−a} + (w_g/γ)(1 − e^{−a}),
    a = γ (V/b) dt: x' = (1 − e^{−a})/dt · (w_g/γ − x); the others get
    x' = (V/b)(w_g − γ x). ``rebuild``: set ``qfrc`` to spring + damper (what ``mj_passive``
    sums on this model) before adding, so that a call in the actuation stage is idempotent
    (``mjd_transitionFD`` skips the position and velocity stages when it perturbs ``act``
    and ``ctrl``). ``state`` (n, 6): θ, θ̇, ẇ, w_g, lift, moment per strip; ``sums`` (n, 6):
    reverse cumulative force and moment sums (scratch).
    """
    n_lag = ints[0]
    n_gust = ints[1]
    adr = ints[2]
    n = ints.shape[0] - 4
    gust_w = gust_fn_w + ctrl[ints[3]]
    if rebuild:
        for i in range(qfrc.shape[0]):
            qfrc[i] = spring[i] + damper[i]
    fx_acc = 0.0
    fz_acc = 0.0
    tx_acc = 0.0
    ty_acc = 0.0
    tz_acc = 0.0
    for k in range(n - 1, -1, -1):
        b = ints[4 + k]
        off = table[0, k]
        wid = table[1, k]
        ex, ey, ez, px, py, pz, theta, theta_dot, vz = strip_kinematics(
            xpos, xmat, cvel, com, b, off
        )
        wg = gust_w * table[2, k]
        q = table[10, k] * theta + table[11, k] * theta_dot + table[12, k] * vz
        rate = table[13, k]
        circ = table[3, k] + table[4, k] * q
        for i in range(n_lag):
            x = act[adr + i * n + k]
            circ += table[_N_FIXED + 2 * i, k] * x
            act_dot[adr + i * n + k] = rate * (q - table[_N_FIXED + 2 * i + 1, k] * x)
        for j in range(n_gust):
            r = _N_FIXED + 2 * n_lag + 3 * j
            x = act[adr + (n_lag + j) * n + k]
            circ += table[r, k] * x
            gamma = table[r + 1, k]
            if table[r + 2, k] != 0.0:
                act_dot[adr + (n_lag + j) * n + k] = (
                    -math.expm1(-gamma * rate * dt) / dt * (wg / gamma - x)
                )
            else:
                act_dot[adr + (n_lag + j) * n + k] = rate * (wg - gamma * x)
        lift_pu = circ + table[5, k] * theta_dot
        moment_pu = table[7, k] * circ + table[6, k] + table[8, k] * theta_dot
        lift = lift_pu * wid
        moment = moment_pu * wid
        drag = table[9, k] * wid
        state[k, 0] = theta
        state[k, 1] = theta_dot
        state[k, 2] = vz
        state[k, 3] = wg
        state[k, 4] = lift_pu
        state[k, 5] = moment_pu
        fx = -drag
        fz = lift
        fx_acc += fx
        fz_acc += fz
        tx_acc += moment * ex + (py * fz)
        ty_acc += moment * ey + (pz * fx - px * fz)
        tz_acc += moment * ez + (-py * fx)
        fw = table[14, k] * wid
        if fw != 0.0:  # world-z force at the mid-chord (chord axis = body x axis)
            qx = px + table[15, k] * xmat[b, 0]
            qy = py + table[15, k] * xmat[b, 3]
            fz_acc += fw
            tx_acc += qy * fw
            ty_acc += -qx * fw
        sums[k, 0] = fx_acc
        sums[k, 1] = 0.0
        sums[k, 2] = fz_acc
        sums[k, 3] = tx_acc
        sums[k, 4] = ty_acc
        sums[k, 5] = tz_acc
    hinge_forces(xaxis, xanchor, sums[:, :3], sums[:, 3:], joints[0], joints[1], joints[2], qfrc)


_unsteady_kernel_python = _unsteady_kernel
if _HAVE_NUMBA:
    _unsteady_kernel_numba = numba.njit(cache=True, nogil=True)(_unsteady_kernel)
else:  # pragma: no cover
    _unsteady_kernel_numba = _unsteady_kernel
