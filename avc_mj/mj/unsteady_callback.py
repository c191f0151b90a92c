"""Unsteady strip aerodynamics in MuJoCo: lag states in ``act``, one fused kernel in
``mjcb_act_dyn``.

The wing's model must carry the lag actuator (:func:`avc_mj.mj.unsteady.add_lag_states`).
:class:`UnsteadyAeroCallback` evaluates :mod:`avc_mj.physics.unsteady` per strip (the same
strip kinematics as :class:`avc_mj.mj.aero_callback.AeroCallback`, whose quasi-steady path
is untouched), writes the lag and gust states' derivatives into ``act_dot`` and rebuilds
``qfrc_passive`` as spring + damper + strip loads. It is installed with
:func:`avc_mj.mj.callbacks.installed` (dispatcher :func:`dispatch_act_dyn`, one
callback per model). See docs/aerodynamics.md.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from avc_mj.config.aero import AeroParams
from avc_mj.core.errors import ArgumentError, AvcMjError
from avc_mj.mj.aero_callback import _HAVE_NUMBA, AeroCallback, GustFunction
from avc_mj.mj.build import WingModel
from avc_mj.physics.gusts import SpanwiseDistribution
from avc_mj.physics.sections import WingSections

if _HAVE_NUMBA:
    import numba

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

    #: Where :func:`avc_mj.mj.callbacks.installed` registers it.
    hook = "act_dyn"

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
        self._ukernel(self.gust_at(d.time), *views, rebuild, self.state, self._sums)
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


#: The callback implementations :func:`make_callback` can build.
BACKENDS = ("native", "numba", "python")

#: Environment variable naming the default backend (a value of :data:`BACKENDS`).
BACKEND_ENV = "AVC_MJ_AERO_CALLBACK"


def default_backend() -> str:
    """The backend :func:`make_callback` uses when none is named: ``$AVC_MJ_AERO_CALLBACK``
    if set, else ``"native"`` (compiled MuJoCo hook) when numba is installed, else
    ``"python"``."""
    import os

    value = os.environ.get(BACKEND_ENV)
    if value is not None:
        if value not in BACKENDS:
            raise ArgumentError(BACKEND_ENV, value, f"one of {BACKENDS}")
        return value
    return "native" if _HAVE_NUMBA else "python"


def make_callback(
    wm: WingModel,
    params: AeroParams,
    gust: GustFunction | None = None,
    spanwise: SpanwiseDistribution | None = None,
    backend: str | None = None,
    horizon_s: float | None = None,
) -> AeroCallback:
    """The callback of ``params.theory``: quasi-steady or unsteady (``wm`` must come from
    ``add_lag_states``), in one of :data:`BACKENDS`.

    ``"native"``: the compiled MuJoCo hook (:mod:`avc_mj.mj.native_callback`; a gust is
    tabulated up to ``horizon_s``, the run's duration); ``"numba"``: the same compiled
    kernel entered from Python every step; ``"python"``: the kernel interpreted (the
    reference of the tests). ``backend=None``: :func:`default_backend`, and the
    Python-entry kernel for a gust without a horizon (it cannot be tabulated).
    """
    if backend is None:
        backend = default_backend()
        if backend == "native" and gust is not None and horizon_s is None:
            backend = "numba"
    if backend not in BACKENDS:
        raise ArgumentError("backend", backend, f"one of {BACKENDS}")
    if backend == "native":
        from avc_mj.mj.native_callback import NativeAeroCallback, NativeUnsteadyAeroCallback

        ncls = NativeUnsteadyAeroCallback if params.unsteady else NativeAeroCallback
        return ncls(wm, params, gust, spanwise, horizon_s=horizon_s)
    cls = UnsteadyAeroCallback if params.unsteady else AeroCallback
    return cls(wm, params, gust, spanwise, backend)
