"""Linear models of the MuJoCo wing, its joint-space modes, and their modal coordinates.

:func:`linearize` differentiates one MuJoCo step (``mjd_transitionFD``, centred) about an
equilibrium and turns the discrete map into a continuous-time model. Two conversions:

``method="euler"`` (default): exact inversion of MuJoCo's semi-implicit Euler step,
    v⁺ = v + h M̃⁻¹ (f(q, v) + B u),  q⁺ = q + h v⁺,  M̃ = M + h·diag(dof_damping)
    (joint damping implicit, "eulerdamp"). The velocity rows of A_d, B_d are h M̃⁻¹ ∂f/∂q,
    I + h M̃⁻¹ ∂f/∂v and h M̃⁻¹ B; multiplying by M̃/h gives ∂f/∂q, ∂f/∂v, B exactly (to
    finite-difference round-off, ~1e-10 relative here) at any step h, and
    A_c = [[0, I], [M⁻¹ ∂f/∂q, M⁻¹ ∂f/∂v]], B_c = [[0], [M⁻¹ B]].
``method="logm"``: the generic conversion A_c = logm(A_d)/h, B_c from the zero-order-hold
    relation B_d = A_c⁻¹ (A_d − I) B_c, of the map of the model's own integrator. This is the
    continuous equivalent of the simulation as run (integrator distortion included). It is
    NOT the continuous model even at small h: the stiffness-proportional damping makes the
    highest modes overdamped with rates c ≈ 2ζ ω_max²/ω_1 ≫ 1/h, the map's error is
    O(c h), and round-off grows as 1/h (docs/mujoco_model.md has the measured table).

``mjd_transitionFD`` runs the full pipeline, so a ``mjcb_passive`` callback installed at call
time (aerodynamics) is part of the result (as explicit forces in f); nothing is cached.

Activations (the lag and gust states of unsteady strip theory, :mod:`avc_mj.mj.unsteady`)
are integrated by explicit Euler, act⁺ = act + h·act_dot(q, v, act, u), so their rows
invert exactly as A_c[act] = (A_d[act] − I[act]) / h, B_c[act] = B_d[act] / h; the forces
they cause enter the velocity rows as ∂f/∂act = M̃ A_d[v, act] / h. Such a model gains the
states ``act[x_w1[k]]`` ... and, with its gust actuator, the input ``w_gust``. The fast
Küssner states that the installed callback integrates exactly for a held gust
(:data:`avc_mj.mj.unsteady_callback.EXACT_GUST_RATE`) are decoupled first-order filters of
the gust whose map is the zero-order hold x⁺ = a x + b_d w, a = e^{λh}: their rows invert
as λ = ln(a)/h, b = λ b_d / (a − 1) (b = b_d/h at a = 1), exactly.
"""

from __future__ import annotations

import control
import mujoco
import numpy as np
import scipy.linalg

from avc_mj.controllers import signals as sig
from avc_mj.core.errors import ArgumentError
from avc_mj.mj.build import WingModel
from avc_mj.mj.callbacks import ACT_REGISTRY
from avc_mj.mj.integrator import MJ_INTEGRATORS, stiffness_and_mass, temporary_options
from avc_mj.mj.unsteady_callback import GUST_ACTUATOR, LAG_ACTUATOR
from avc_mj.physics.theodorsen import JONES_WAGNER

METHODS = ("euler", "logm")


def _vector(value: np.ndarray | None, size: int, default: np.ndarray, field: str) -> np.ndarray:
    if value is None:
        return default.copy()
    arr = np.asarray(value, dtype=float).ravel()
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ArgumentError(field, value, f"{size} finite numbers")
    return arr


def linearize(
    wm: WingModel,
    *,
    qpos: np.ndarray | None = None,
    ctrl: np.ndarray | None = None,
    act: np.ndarray | None = None,
    eps: float = 1e-6,
    dt_s: float | None = None,
    method: str = "euler",
) -> control.StateSpace:
    """Continuous-time linear model of the MuJoCo wing about (qpos, qvel = 0, ctrl).

    Parameters
    ----------
    wm : WingModel
        The wing (its model's time step and integrator are changed during the call and
        restored).
    qpos : array, optional
        Equilibrium joint angles (default ``qpos0``, the straight wing).
    ctrl : array, optional
        Actuator inputs there (default zero): patch volts, then F_tip, T_tip.
    act : array, optional
        Activations there (lag states; default zero, their rest value at zero lift).
    eps : float
        Finite-difference perturbation of ``mjd_transitionFD`` (centred).
    dt_s : float, optional
        Step of the differentiated map (default: the model's time step).
    method : str
        ``"euler"`` (exact, default) or ``"logm"`` (see the module docstring).

    Returns
    -------
    control.StateSpace
        States ``qpos[<joint>]`` then ``qvel[<joint>]`` (then ``act[...]``); inputs ``V[k]``,
        ``F_tip``, ``T_tip`` (then ``w_gust``); outputs ``wm.output_names`` (tip_w,
        tip_theta, root_M, root_T, s[k]).
    """
    if method not in METHODS:
        raise ArgumentError("method", method, f"one of {METHODS}")
    if not (eps > 0.0 and np.isfinite(eps)):
        raise ArgumentError("eps", eps, "a small positive number")
    m = wm.model
    dt = m.opt.timestep if dt_s is None else dt_s
    if not (dt > 0.0 and np.isfinite(dt)):
        raise ArgumentError("dt_s", dt_s, "a positive time step, s")
    if method == "logm" and m.opt.integrator == MJ_INTEGRATORS["rk4"]:
        raise ArgumentError(
            "method", method, "'euler' for an RK4 model (no RK4 in mjd_transitionFD)"
        )
    d = mujoco.MjData(m)
    d.qpos[:] = _vector(qpos, m.nq, m.qpos0, "qpos")
    d.qvel[:] = 0.0
    d.ctrl[:] = _vector(ctrl, m.nu, np.zeros(m.nu), "ctrl")
    if m.na:
        d.act[:] = _vector(act, m.na, np.zeros(m.na), "act")
    nv, nx = m.nv, 2 * m.nv + m.na
    Ad = np.zeros((nx, nx))
    Bd = np.zeros((nx, m.nu))
    Cd = np.zeros((m.nsensordata, nx))
    Dd = np.zeros((m.nsensordata, m.nu))
    # the model itself (not a copy: a callback may recognise its model by address)
    with temporary_options(m, dt, "euler" if method == "euler" else None):
        mujoco.mj_forward(m, d)
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(m, d, M)  # at the equilibrium (includes armature)
        mujoco.mjd_transitionFD(m, d, eps, True, Ad, Bd, Cd, Dd)
    if method == "euler":
        Ac, Bc = _invert_euler(m, M, Ad, Bd, dt)
        cb = ACT_REGISTRY.get(m._address)
        exact = cb.exact_act_rows() if hasattr(cb, "exact_act_rows") else np.zeros(0, int)
        _invert_hold(Ac, Bc, Ad, Bd, 2 * nv + exact, dt)
    else:
        Ac = np.real(scipy.linalg.logm(Ad)) / dt
        Bc = np.linalg.solve(Ad - np.eye(nx), Ac @ Bd)
    rows = wm.output_rows  # outputs = rows @ sensordata
    joints = wm.joint_names
    n_patch = len(wm.patch_actuator_ids)
    inputs = sig.family(sig.VOLTAGE, n_patch) + [sig.TIP_FORCE, sig.TIP_TORQUE]
    order = list(wm.patch_actuator_ids) + [wm.tip_force_actuator_id, wm.tip_torque_actuator_id]
    gust_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, wm.prefix + GUST_ACTUATOR)
    if gust_id >= 0:
        inputs.append(sig.GUST)
        order.append(gust_id)
    dof_of = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in joints]
    act_rows, act_names = _activation_states(wm)
    states = np.concatenate([dof_of, nv + np.asarray(dof_of), 2 * nv + act_rows]).astype(int)
    return control.ss(
        Ac[np.ix_(states, states)],
        Bc[np.ix_(states, order)],
        (rows @ Cd)[:, states],
        (rows @ Dd)[:, order],
        states=[sig.indexed(sig.JOINT_POSITION, j) for j in joints]
        + [sig.indexed(sig.JOINT_VELOCITY, j) for j in joints]
        + act_names,
        inputs=inputs,
        outputs=list(wm.output_names),
        name=f"{wm.wing.name}_mujoco",
    )


def _activation_states(wm: WingModel) -> tuple[np.ndarray, list[str]]:
    """Rows (in ``act``) and names of the wing's lag-actuator activations (none: empty)."""
    m = wm.model
    lag_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, wm.prefix + LAG_ACTUATOR)
    if lag_id < 0:
        return np.zeros(0, dtype=int), []
    adr, num = int(m.actuator_actadr[lag_id]), int(m.actuator_actnum[lag_id])
    n_gust = num // wm.segments - len(JONES_WAGNER)  # the Küssner terms of the model's build
    if num % wm.segments or n_gust < 1:
        raise ArgumentError(
            "model",
            num,
            f"(Wagner + Küssner terms) × {wm.segments} activations on '{LAG_ACTUATOR}'",
        )
    tags = [f"x_w{i + 1}" for i in range(len(JONES_WAGNER))]
    tags += [f"x_g{j + 1}" for j in range(n_gust)]
    names = [f"act[{t}[{k}]]" for t in tags for k in range(wm.segments)]
    return adr + np.arange(num), names


def _invert_hold(
    Ac: np.ndarray, Bc: np.ndarray, Ad: np.ndarray, Bd: np.ndarray, rows: np.ndarray, h: float
) -> None:
    """Rows ``rows`` of (Ac, Bc) from the zero-order-hold map of decoupled first-order
    states (module docstring), in place; checks that A_d has only their diagonal there."""
    for r in rows:
        a = Ad[r, r]
        off = np.abs(np.delete(Ad[r], r)).max(initial=0.0)
        if off > 1e-9 * max(abs(a), 1.0) or not 0.0 < a <= 1.0:
            raise ArgumentError("model", int(r), "a decoupled decaying gust state (exact row)")
        lam = np.log(a) / h
        Ac[r] = 0.0
        Ac[r, r] = lam
        Bc[r] = Bd[r] / h if a == 1.0 else lam * Bd[r] / (a - 1.0)


def _invert_euler(
    m: mujoco.MjModel, M: np.ndarray, Ad: np.ndarray, Bd: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact continuous (A, B) behind a semi-implicit Euler map (module docstring).

    Assumes the implicit part of the step is the joint damping only (no tendon damping),
    which is how :func:`avc_mj.mj.build.build_wing` builds; activations are explicit.
    """
    if np.any(m.tendon_damping):
        raise ArgumentError("model", m.na, "no tendon damping (method='euler')")
    nv, na = m.nv, m.na
    M_tilde = M.copy()
    if not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP:
        M_tilde += h * np.diag(m.dof_damping)
    v = slice(nv, 2 * nv)
    f_q = M_tilde @ Ad[v, :nv] / h
    f_v = M_tilde @ (Ad[v, v] - np.eye(nv)) / h
    f_a = M_tilde @ Ad[v, 2 * nv :] / h
    b_u = M_tilde @ Bd[v] / h
    Ac = np.zeros((2 * nv + na, 2 * nv + na))
    Ac[:nv, v] = np.eye(nv)
    Ac[v] = np.linalg.solve(M, np.hstack([f_q, f_v, f_a]))
    Bc = np.vstack([np.zeros((nv, m.nu)), np.linalg.solve(M, b_u), np.zeros((na, m.nu))])
    if na:
        Ac[2 * nv :] = (Ad[2 * nv :] - np.eye(2 * nv + na)[2 * nv :]) / h
        Bc[2 * nv :] = Bd[2 * nv :] / h
    return Ac, Bc


def joint_modes(wm: WingModel) -> tuple[np.ndarray, np.ndarray]:
    """Undamped modes of the joint chain: ω (rad/s, ascending) and mass-normalised vectors.

    From the joint stiffness and ``mj_fullM`` at qpos0 (``scipy.linalg.eigh``). Vectors are
    columns in dof order (nv × nv).
    """
    K, M = stiffness_and_mass(wm.model)
    w2, vec = scipy.linalg.eigh(K, M)
    return np.sqrt(np.clip(w2, 0.0, None)), vec
