"""Strip-theory aerodynamics in MuJoCo, from a ``mjcb_passive`` callback.

Each segment body is one strip (its span range in the model, centred on its node). Every
physics step the callback reads, for each strip, the twist θ (elevation of the body's chord
axis), the twist rate θ̇ (body angular velocity about its span axis), the plunge rate ẇ (world
z velocity of the strip's elastic-axis point) and the gust w_g(t)·f(s); evaluates the strip
loads; and adds their generalized forces to ``qfrc_passive``. The loads are the affine map of
:mod:`avc_mj.physics.aero` (quasi-steady strip theory is affine in θ, θ̇, ẇ, w_g): its
coefficients are taken from :func:`avc_mj.physics.aero.strip_loads_linear` and
:func:`avc_mj.physics.aero.strip_loads_steady` at the strips' chord and elastic axis, so no
aerodynamic formula is written here.

Generalized forces: for a hinge chain the Jacobian transpose of a force F at p and a couple τ
on body b is, on a hinge with world axis a through anchor x that carries b,
a·(τ + (p − x) × F); summed over the outboard bodies this needs only the reverse cumulative
sums of F and of τ + p × F. The same sum is done by a numba kernel (default, when numba is
installed) or by the Python interpreter (same code); both are tested against ``mj_applyFT``.

A wing may hang under a moving body (:func:`avc_mj.mj.build.attach_wing`): the strip
velocities come from each segment body's own velocity, and the resultant of the strip loads
is also applied to the chain above the wing root (``mj_applyFT`` on the root's parent), so
the generalized forces are the full Jacobian transpose. The strip angle and the load
directions are those of the wind-tunnel frame (flight along world +x, small angles).

MuJoCo callbacks are process-global. :func:`installed` registers a callback per model in
one dispatcher, so several aeroelastic models can be stepped in one process; each callback
acts only on its own model.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator

import mujoco
import numpy as np

from avc_mj.config.aero import AeroParams
from avc_mj.core.errors import AvcMjError
from avc_mj.mj.build import WingModel
from avc_mj.physics.aero import strip_loads_linear, strip_loads_steady
from avc_mj.physics.gusts import SpanwiseDistribution
from avc_mj.physics.sections import WingSections

try:  # numba buys a ~10x cheaper callback (benchmarks/aero_callback.py)
    import numba

    _HAVE_NUMBA = True
except ImportError:  # pragma: no cover - numba is a declared dependency
    _HAVE_NUMBA = False

GustFunction = Callable[[float], float]

#: Installed callbacks by the address of their MjModel (see :func:`installed`).
_REGISTRY: dict[int, AeroCallback] = {}


def _strip_kernel(
    gust_w: float,
    xpos: np.ndarray,
    xmat: np.ndarray,
    cvel: np.ndarray,
    com: np.ndarray,
    bodies: np.ndarray,
    offset: np.ndarray,
    width: np.ndarray,
    coef: np.ndarray,
    factor: np.ndarray,
    xanchor: np.ndarray,
    xaxis: np.ndarray,
    jnt_slot: np.ndarray,
    jnt_ids: np.ndarray,
    jnt_dof: np.ndarray,
    qfrc: np.ndarray,
    state: np.ndarray,
    sum_f: np.ndarray,
    sum_t: np.ndarray,
) -> None:
    """Add the strip loads' generalized forces to ``qfrc`` (loops: compiled by numba).

    ``coef`` rows: L0, L_θ, L_θ̇, L_ẇ, L_g, M0, M_θ, M_θ̇, M_ẇ, M_g, D0 (per unit span).
    ``state`` (n, 6) receives θ, θ̇, ẇ, w_g, lift and moment per unit span of each strip
    (for logging and tests).
    """
    n = bodies.shape[0]
    fx_acc = 0.0
    fy_acc = 0.0
    fz_acc = 0.0
    tx_acc = 0.0
    ty_acc = 0.0
    tz_acc = 0.0
    for k in range(n - 1, -1, -1):
        b = bodies[k]
        # span direction e = −(body y axis); chord axis x = body x axis
        ex = -xmat[b, 1]
        ey = -xmat[b, 4]
        ez = -xmat[b, 7]
        px = xpos[b, 0] + offset[k] * ex
        py = xpos[b, 1] + offset[k] * ey
        pz = xpos[b, 2] + offset[k] * ez
        wx = cvel[b, 0]
        wy = cvel[b, 1]
        wz = cvel[b, 2]
        rx = px - com[0]
        ry = py - com[1]
        vz = cvel[b, 5] + wx * ry - wy * rx
        theta = math.asin(min(1.0, max(-1.0, xmat[b, 6])))
        theta_dot = wx * ex + wy * ey + wz * ez
        wg = gust_w * factor[k]
        lift = (
            coef[0, k]
            + coef[1, k] * theta
            + coef[2, k] * theta_dot
            + coef[3, k] * vz
            + coef[4, k] * wg
        ) * width[k]
        moment = (
            coef[5, k]
            + coef[6, k] * theta
            + coef[7, k] * theta_dot
            + coef[8, k] * vz
            + coef[9, k] * wg
        ) * width[k]
        drag = coef[10, k] * width[k]
        state[k, 0] = theta
        state[k, 1] = theta_dot
        state[k, 2] = vz
        state[k, 3] = wg
        state[k, 4] = lift / width[k]
        state[k, 5] = moment / width[k]
        # force (−D, 0, L) at p, couple M e; moment about the world origin: τ + p × F
        fx = -drag
        fz = lift
        fx_acc += fx
        fz_acc += fz
        tx_acc += moment * ex + (py * fz)
        ty_acc += moment * ey + (pz * fx - px * fz)
        tz_acc += moment * ez + (-py * fx)
        sum_f[k, 0] = fx_acc
        sum_f[k, 1] = fy_acc
        sum_f[k, 2] = fz_acc
        sum_t[k, 0] = tx_acc
        sum_t[k, 1] = ty_acc
        sum_t[k, 2] = tz_acc
    for i in range(jnt_ids.shape[0]):
        j = jnt_ids[i]
        k = jnt_slot[i]
        ax = xaxis[j, 0]
        ay = xaxis[j, 1]
        az = xaxis[j, 2]
        x0 = xanchor[j, 0]
        x1 = xanchor[j, 1]
        x2 = xanchor[j, 2]
        f0 = sum_f[k, 0]
        f1 = sum_f[k, 1]
        f2 = sum_f[k, 2]
        # a · (S_T − x × S_F)
        cx = x1 * f2 - x2 * f1
        cy = x2 * f0 - x0 * f2
        cz = x0 * f1 - x1 * f0
        qfrc[jnt_dof[i]] += (
            ax * (sum_t[k, 0] - cx) + ay * (sum_t[k, 1] - cy) + az * (sum_t[k, 2] - cz)
        )


_strip_kernel_python = _strip_kernel
if _HAVE_NUMBA:
    _strip_kernel_numba = numba.njit(cache=True, nogil=True)(_strip_kernel)
else:  # pragma: no cover
    _strip_kernel_numba = _strip_kernel


class AeroCallback:
    """Quasi-steady strip aerodynamics for one :class:`WingModel`.

    Parameters
    ----------
    wm : WingModel
        The compiled wing.
    params : AeroParams
        Flight condition (usually ``wm.wing.aero``).
    gust : callable, optional
        ``gust(t_s) -> w_g`` (m/s, up) at the wing's flight-path station; e.g.
        ``lambda t: field.velocity_m_s(t)``. None: still air.
    spanwise : SpanwiseDistribution, optional
        Spanwise gust factor f(s/L) (default uniform).
    backend : {"numba", "python"}
        "numba" (default when available) or the plain-Python loop of the same kernel
        (slow; used by tests to check the compiled one).
    """

    def __init__(
        self,
        wm: WingModel,
        params: AeroParams,
        gust: GustFunction | None = None,
        spanwise: SpanwiseDistribution | None = None,
        backend: str = "numba",
    ) -> None:
        self.wm = wm
        self.params = params
        self.gust = gust
        m = wm.model
        self._address = m._address
        lo, hi = wm.strip_bounds_m
        self.strip_center_m = 0.5 * (lo + hi)
        self.strip_width_m = hi - lo
        sections = wm.sections if wm.sections is not None else WingSections(wm.wing)
        props = sections.arrays(self.strip_center_m)
        chord, ea = props["chord_m"], props["elastic_axis_chord"]
        der = strip_loads_linear(params, chord, ea)
        mask = None
        if params.aileron is not None:
            edges = np.concatenate([lo, [hi[-1]]])
            mask = params.aileron.coverage(edges)
        steady = strip_loads_steady(params, chord, ea, mask)
        self.coef = np.ascontiguousarray(
            np.vstack(
                [
                    steady.lift_n_per_m,
                    der.dlift_dtwist,
                    der.dlift_dtwist_rate,
                    der.dlift_dplunge_rate,
                    der.dlift_dgust,
                    steady.moment_nm_per_m,
                    der.dmoment_dtwist,
                    der.dmoment_dtwist_rate,
                    der.dmoment_dplunge_rate,
                    der.dmoment_dgust,
                    steady.drag_n_per_m,
                ]
            )
        )
        sw = spanwise or SpanwiseDistribution("uniform")
        self.factor = np.ascontiguousarray(sw.factor(self.strip_center_m / wm.span_m))
        self.bodies = np.asarray(wm.segment_body_ids, dtype=np.int64)
        self.offset = np.ascontiguousarray(self.strip_center_m - wm.hinge_s_m)
        self.width = np.ascontiguousarray(self.strip_width_m)
        slot_of_body = {int(b): k for k, b in enumerate(self.bodies)}
        jnt_ids, slots, dofs = [], [], []
        for j in range(m.njnt):
            b = int(m.jnt_bodyid[j])
            if b in slot_of_body and m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                jnt_ids.append(j)
                slots.append(slot_of_body[b])
                dofs.append(int(m.jnt_dofadr[j]))
        self.jnt_ids = np.array(jnt_ids, dtype=np.int64)
        self.jnt_slot = np.array(slots, dtype=np.int64)
        self.jnt_dof = np.array(dofs, dtype=np.int64)
        self.root_body = int(m.body_rootid[self.bodies[0]])
        # a wing under a moving body: its loads also act on the chain above the root
        self.parent_body = int(m.body_parentid[self.bodies[0]])
        self._origin = np.zeros(3)
        self._moving_root = False
        b = self.parent_body
        while b != 0:
            self._moving_root |= bool(m.body_dofnum[b] > 0)
            b = int(m.body_parentid[b])
        n = len(self.bodies)
        self.state = np.zeros((n, 6))
        self._sum_f = np.zeros((n, 3))
        self._sum_t = np.zeros((n, 3))
        if backend not in ("numba", "python"):
            raise ValueError(f"backend = {backend!r}: 'numba' or 'python'")
        self._kernel = _strip_kernel_numba if backend == "numba" else _strip_kernel_python
        self._views: tuple | None = None
        self._views_of: int | None = None

    # -- evaluation ----------------------------------------------------------------------
    def _bind(self, d: mujoco.MjData) -> tuple:
        if self._views_of != d._address:
            self._views = (
                d.xpos,
                d.xmat,
                d.cvel,
                d.subtree_com[self.root_body],
                d.xanchor,
                d.xaxis,
                d.qfrc_passive,
            )
            self._views_of = d._address
        return self._views  # type: ignore[return-value]

    def gust_at(self, t_s: float) -> float:
        """Gust velocity at the flight-path station at time ``t_s`` (0 without a gust)."""
        return 0.0 if self.gust is None else float(self.gust(t_s))

    def apply(self, d: mujoco.MjData) -> None:
        """Add the aerodynamic generalized forces of the current state to ``qfrc_passive``."""
        xpos, xmat, cvel, com, xanchor, xaxis, qfrc = self._bind(d)
        self._kernel(
            self.gust_at(d.time),
            xpos,
            xmat,
            cvel,
            com,
            self.bodies,
            self.offset,
            self.width,
            self.coef,
            self.factor,
            xanchor,
            xaxis,
            self.jnt_slot,
            self.jnt_ids,
            self.jnt_dof,
            qfrc,
            self.state,
            self._sum_f,
            self._sum_t,
        )
        if self._moving_root:
            # resultant force, and moment about the world origin, on the root's parent chain
            mujoco.mj_applyFT(
                self.wm.model,
                d,
                self._sum_f[0],
                self._sum_t[0],
                self._origin,
                self.parent_body,
                qfrc,
            )

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if m._address == self._address:
            self.apply(d)

    def strip_loads_now(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lift (N/m), moment about the EA (N·m/m) and drag of each strip at the last call."""
        return self.state[:, 4].copy(), self.state[:, 5].copy(), self.coef[10].copy()


def _dispatch(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """The process-global ``mjcb_passive``: the callback registered for ``m``, if any."""
    callback = _REGISTRY.get(m._address)
    if callback is not None:
        callback.apply(d)


@contextlib.contextmanager
def installed(callback: AeroCallback) -> Iterator[AeroCallback]:
    """Register ``callback`` for its model in MuJoCo's process-global ``mjcb_passive``
    (an :class:`UnsteadyAeroCallback`: in ``mjcb_act_dyn``).

    Several callbacks (one per model) can be installed at once; each acts on its own model.
    Build (compile) models before entering: MuJoCo's compiler runs the passive callback
    on an internal model that the Python bindings cannot wrap, and compiling fails.
    Raises if a different callback is already installed for the same model; restores the
    previous callback (normally none) when the last one of its kind leaves, also on error.
    """
    unsteady = isinstance(callback, UnsteadyAeroCallback)
    registry: dict = _ACT_REGISTRY if unsteady else _REGISTRY
    get_cb = mujoco.get_mjcb_act_dyn if unsteady else mujoco.get_mjcb_passive
    set_cb = mujoco.set_mjcb_act_dyn if unsteady else mujoco.set_mjcb_passive
    dispatch = _dispatch_act_dyn if unsteady else _dispatch
    key = callback._address
    other = _REGISTRY.get(key) or _ACT_REGISTRY.get(key)
    if other is callback:  # nested use of the same callback
        yield callback
        return
    if other is not None:
        raise AvcMjError(
            f"an aerodynamic callback is already installed for model '{other.wm.wing.name}' "
            "(one callback per model)"
        )
    previous = get_cb() if not registry else None
    if not registry:
        set_cb(dispatch)
    registry[key] = callback
    try:
        yield callback
    finally:
        del registry[key]
        if not registry:
            set_cb(previous)


# ---------------------------------------------------------------------------------------
# unsteady strip theory: lag states in MuJoCo's act, one fused kernel in mjcb_act_dyn
# ---------------------------------------------------------------------------------------

#: Names (after the wing's prefix) of the actuators :func:`avc_mj.mj.unsteady.add_lag_states`
#: adds: a ``general`` actuator with ``dyntype="user"``, zero gain, whose activations are
#: the lag and gust states, and a stateless zero-gain actuator whose ``ctrl`` is a gust
#: velocity (m/s, added to the gust function), so that a linearisation has a gust column.
LAG_ACTUATOR = "aero_lag"
GUST_ACTUATOR = "w_gust"

#: Rows of the unsteady coefficient table ``table`` (per strip, per unit span), followed by
#: two rows per lag term (lift per state lc A_i β_i, β_i) and per gust term (lc B_j γ_j, γ_j).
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
    rebuild: bool,
    state: np.ndarray,
    sums: np.ndarray,
) -> None:
    """Strip loads with lag states: act_dot and the generalized forces (loops: numba).

    ``ints``: [n_lag, n_gust, act address, gust actuator id, body ids...]; ``joints`` (3, nj):
    joint ids, strip slots, dof addresses; ``table``: :data:`_U_ROWS` then the lag and gust
    rows. Activations are term-major (x_w1 of every strip, x_w2, ..., x_g1, ...). The gust
    is ``gust_fn_w`` plus the gust actuator's ``ctrl``. ``rebuild``: set ``qfrc`` to
    spring + damper (what ``mj_passive`` sums on this model) before adding, so that a call in
    the actuation stage is idempotent (``mjd_transitionFD`` skips the position and velocity
    stages when it perturbs ``act`` and ``ctrl``). ``state`` (n, 6): θ, θ̇, ẇ, w_g, lift,
    moment per strip; ``sums`` (n, 6): reverse cumulative force and moment sums (scratch).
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
        ex = -xmat[b, 1]
        ey = -xmat[b, 4]
        ez = -xmat[b, 7]
        px = xpos[b, 0] + off * ex
        py = xpos[b, 1] + off * ey
        pz = xpos[b, 2] + off * ez
        wx = cvel[b, 0]
        wy = cvel[b, 1]
        wz = cvel[b, 2]
        rx = px - com[0]
        ry = py - com[1]
        vz = cvel[b, 5] + wx * ry - wy * rx
        theta = math.asin(min(1.0, max(-1.0, xmat[b, 6])))
        theta_dot = wx * ex + wy * ey + wz * ez
        wg = gust_w * table[2, k]
        q = table[10, k] * theta + table[11, k] * theta_dot + table[12, k] * vz
        rate = table[13, k]
        circ = table[3, k] + table[4, k] * q
        for i in range(n_lag):
            x = act[adr + i * n + k]
            circ += table[_N_FIXED + 2 * i, k] * x
            act_dot[adr + i * n + k] = rate * (q - table[_N_FIXED + 2 * i + 1, k] * x)
        for j in range(n_gust):
            r = _N_FIXED + 2 * (n_lag + j)
            x = act[adr + (n_lag + j) * n + k]
            circ += table[r, k] * x
            act_dot[adr + (n_lag + j) * n + k] = rate * (wg - table[r + 1, k] * x)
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
    for i in range(joints.shape[1]):
        j = joints[0, i]
        k = joints[1, i]
        ax = xaxis[j, 0]
        ay = xaxis[j, 1]
        az = xaxis[j, 2]
        x0 = xanchor[j, 0]
        x1 = xanchor[j, 1]
        x2 = xanchor[j, 2]
        f0 = sums[k, 0]
        f1 = sums[k, 1]
        f2 = sums[k, 2]
        cx = x1 * f2 - x2 * f1
        cy = x2 * f0 - x0 * f2
        cz = x0 * f1 - x1 * f0
        qfrc[joints[2, i]] += (
            ax * (sums[k, 3] - cx) + ay * (sums[k, 4] - cy) + az * (sums[k, 5] - cz)
        )


_unsteady_kernel_python = _unsteady_kernel
if _HAVE_NUMBA:
    _unsteady_kernel_numba = numba.njit(cache=True, nogil=True)(_unsteady_kernel)
else:  # pragma: no cover
    _unsteady_kernel_numba = _unsteady_kernel


class UnsteadyAeroCallback(AeroCallback):
    """Unsteady strip aerodynamics (:mod:`avc_mj.physics.unsteady`) for one wing whose model
    carries the lag actuator (:func:`avc_mj.mj.unsteady.add_lag_states`).

    Installed with :func:`installed` like :class:`AeroCallback`, but evaluated in
    ``mjcb_act_dyn`` (the actuation stage), where it writes the lag and gust states'
    derivatives into ``act_dot`` and rebuilds ``qfrc_passive`` as spring + damper + strip
    loads: the loads depend on the activations, and ``mjd_transitionFD`` re-runs only the
    actuation stage when it perturbs them (UNSTEADY_AERO.md). The apparent mass is part of
    the segment bodies' inertia (added by ``add_lag_states``); with gravity its weight is
    cancelled by an upward strip force at the mid-chord. Parameters as :class:`AeroCallback`;
    ``gravity_m_s2`` is read from the model.
    """

    def __init__(
        self,
        wm: WingModel,
        params: AeroParams,
        gust: GustFunction | None = None,
        spanwise: SpanwiseDistribution | None = None,
        backend: str = "numba",
    ) -> None:
        from avc_mj.physics.unsteady import UnsteadyStripModel

        super().__init__(wm, params, gust, spanwise, backend)
        m = wm.model
        self.lag_actuator_id = mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_ACTUATOR, wm.prefix + LAG_ACTUATOR
        )
        self.gust_actuator_id = mujoco.mj_name2id(
            m, mujoco.mjtObj.mjOBJ_ACTUATOR, wm.prefix + GUST_ACTUATOR
        )
        if self.lag_actuator_id < 0 or self.gust_actuator_id < 0:
            raise AvcMjError(
                f"wing '{wm.wing.name}' has no lag actuator: build it with "
                "avc_mj.mj.unsteady.add_lag_states for the unsteady theory"
            )
        lo, hi = wm.strip_bounds_m
        sections = wm.sections if wm.sections is not None else WingSections(wm.wing)
        props = sections.arrays(self.strip_center_m)
        mask = None
        if params.aileron is not None:
            mask = params.aileron.coverage(np.concatenate([lo, [hi[-1]]]))
        strips = UnsteadyStripModel(params, props["chord_m"], props["elastic_axis_chord"], mask)
        self.strips = strips
        n = len(self.bodies)
        self.act_adr = int(m.actuator_actadr[self.lag_actuator_id])
        self.act_num = int(m.actuator_actnum[self.lag_actuator_id])
        if self.act_num != (strips.n_lag + strips.n_gust) * n:
            raise AvcMjError(
                f"lag actuator of '{wm.wing.name}' holds {self.act_num} states, expected "
                f"{(strips.n_lag + strips.n_gust) * n}"
            )
        if m.ngravcomp or m.opt.density > 0.0 or m.opt.viscosity > 0.0:
            raise AvcMjError(
                f"wing '{wm.wing.name}': the unsteady callback rebuilds qfrc_passive as spring "
                "+ damper; gravity compensation and fluid forces are not supported"
            )
        body = strips.added_body()
        # the weight of an apparent mass held by the bodies is cancelled; as tendon armature
        # (wings with lag hinges, avc_mj.mj.unsteady) it has none
        tendons = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, wm.prefix + "am_n1") >= 0
        g = 0.0 if tendons else -float(m.opt.gravity[2])
        ones = np.ones(n)
        rows = [
            self.offset,
            self.width,
            self.factor,
            strips.lift_const,
            strips.lift_per_downwash * strips.direct_fraction,
            strips.nc_lift_per_twist_rate,
            strips.moment_const,
            strips.moment_arm_m,
            strips.nc_moment_per_twist_rate,
            strips.drag,
            strips.downwash_per_twist,
            strips.downwash_per_twist_rate,
            strips.downwash_per_plunge_rate,
            strips.rate_per_s * ones,
            body.mass_kg_m * g,
            body.offset_m,
        ]
        for lift, rate in zip(strips.lag_lift_coefficients(), strips.lag_rate, strict=True):
            rows += [lift, rate * ones]
        for lift, rate in zip(strips.gust_lift_coefficients(), strips.gust_rate, strict=True):
            rows += [lift, rate * ones]
        self.table = np.ascontiguousarray(np.vstack(rows))
        self.ints = np.concatenate(
            [[strips.n_lag, strips.n_gust, self.act_adr, self.gust_actuator_id], self.bodies]
        ).astype(np.int64)
        self.joints = np.ascontiguousarray(
            np.vstack([self.jnt_ids, self.jnt_slot, self.jnt_dof]).astype(np.int64)
        )
        self._sums = np.zeros((n, 6))
        self._ukernel = _unsteady_kernel_numba if backend == "numba" else _unsteady_kernel_python
        self._uviews: tuple | None = None
        self._uviews_of: int | None = None

    def _ubind(self, d: mujoco.MjData) -> tuple:
        self._uviews = (
            d.xpos,
            d.xmat,
            d.cvel,
            d.subtree_com[self.root_body],
            self.ints,
            self.joints,
            self.table,
            d.act,
            d.act_dot,
            d.xanchor,
            d.xaxis,
            d.qfrc_passive,
            d.qfrc_spring,
            d.qfrc_damper,
            d.ctrl,
        )
        self._uviews_of = d._address
        return self._uviews

    def _run(self, d: mujoco.MjData, rebuild: bool) -> None:
        views = self._uviews if self._uviews_of == d._address else self._ubind(d)
        gust = 0.0 if self.gust is None else float(self.gust(d.time))
        self._ukernel(gust, *views, rebuild, self.state, self._sums)
        if self._moving_root:
            mujoco.mj_applyFT(
                self.wm.model,
                d,
                self._sums[0, :3].copy(),
                self._sums[0, 3:].copy(),
                self._origin,
                self.parent_body,
                d.qfrc_passive,
            )

    def apply(self, d: mujoco.MjData) -> None:
        """Add the strip loads of the current state (activations included) to
        ``qfrc_passive`` (and write ``act_dot``); for use outside the pipeline (trim)."""
        self._run(d, False)

    def act_dyn(self, d: mujoco.MjData) -> None:
        """The ``mjcb_act_dyn`` work: act_dot, and qfrc_passive rebuilt with the loads."""
        self._run(d, True)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if m._address == self._address:
            self.act_dyn(d)

    def lag_state_labels(self) -> list[str]:
        """Names of the activations, in order: ``x_w1[k]`` ... ``x_g2[k]`` (k = strip)."""
        n = len(self.bodies)
        tags = [f"x_w{i + 1}" for i in range(self.strips.n_lag)]
        tags += [f"x_g{j + 1}" for j in range(self.strips.n_gust)]
        return [f"{t}[{k}]" for t in tags for k in range(n)]

    def steady_states(self, d: mujoco.MjData) -> np.ndarray:
        """Activations at rest in the state of ``d`` (x_i = Q/β_i, x_gj = w_g/γ_j), after
        ``mj_forward`` (kinematics) of ``d``."""
        scratch = mujoco.MjData(self.wm.model)
        scratch.qpos[:] = d.qpos
        scratch.qvel[:] = d.qvel
        scratch.act[:] = d.act
        scratch.ctrl[:] = d.ctrl
        scratch.time = d.time
        mujoco.mj_forward(self.wm.model, scratch)
        self.apply(scratch)
        theta, theta_dot, vz, wg = (self.state[:, i].copy() for i in range(4))
        x, xg = self.strips.steady_states(theta, theta_dot, vz, wg)
        return np.concatenate([x.ravel(), xg.ravel()])

    def start_at_rest(self, d: mujoco.MjData) -> None:
        """Set the lag and gust states of ``d`` to their steady values (a run starting at
        trim then starts without a Wagner transient)."""
        d.act[self.act_adr : self.act_adr + self.act_num] = self.steady_states(d)


#: Installed unsteady callbacks by the address of their MjModel (``mjcb_act_dyn``).
_ACT_REGISTRY: dict[int, UnsteadyAeroCallback] = {}


def _dispatch_act_dyn(m: mujoco.MjModel, d: mujoco.MjData, actuator_id: int) -> float:
    """The process-global ``mjcb_act_dyn``: the unsteady callback registered for ``m``.

    With ``actdim`` > 1 MuJoCo ignores the returned value (act_dot is written in place)."""
    callback = _ACT_REGISTRY.get(m._address)
    if callback is not None and actuator_id == callback.lag_actuator_id:
        callback.act_dyn(d)
    return 0.0


def make_callback(
    wm: WingModel,
    params: AeroParams,
    gust: GustFunction | None = None,
    spanwise: SpanwiseDistribution | None = None,
    backend: str = "numba",
) -> AeroCallback:
    """The callback of ``params.theory``: :class:`AeroCallback` (quasi-steady) or
    :class:`UnsteadyAeroCallback` (``wm`` must come from ``add_lag_states``)."""
    cls = UnsteadyAeroCallback if params.unsteady else AeroCallback
    return cls(wm, params, gust, spanwise, backend)
