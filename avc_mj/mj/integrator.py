"""Time step and integrator of the MuJoCo wing: stability limit and numerical damping.

The hinge springs are integrated explicitly by every MuJoCo integrator except ``discrete``,
so the step is bounded by the highest undamped frequency ω_max of the chain, from the
generalized eigenproblem K v = ω² M v (joint stiffness, ``mj_fullM`` at qpos0):

- ``euler`` (MuJoCo's semi-implicit, i.e. symplectic, Euler with the joint damping
  implicit), ``implicitfast`` and ``implicit`` (implicit in velocity only) give the same
  map here. For one mode (ω, damping rate c) it is stable iff (ω dt)² < 4 + 2 c dt, so
  dt < 2/ω_max is the limit, conservative when there is damping.
- ``rk4`` treats the damping explicitly, and the stiffness-proportional law makes the
  highest modes overdamped with rates c ≈ 2ζ ω_max²/ω_1 far beyond ω_max: the limit is the
  largest dt with |R(λ dt)| ≤ 1, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24, for every eigenvalue λ
  of the damped chain (2√2/ω_max, the imaginary-axis extent, without damping). On the UAV
  wing this is 10 (N = 16) to 40 (N = 32) times below the Euler step.

``auto`` picks ``euler``: one passive callback per step (RK4 needs four), the cheapest step,
symplectic (it adds no amplitude damping to undamped modes; docs/mujoco_model.md has the
measured table), damping treated implicitly, and supported by ``mjd_transitionFD`` (RK4 is
not). See docs/mujoco_model.md, "Time step and integrator".
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import scipy.linalg
import scipy.optimize

from avc_mj.core.errors import ArgumentError, ConfigError

_ARGS = "<arguments>"

#: Stability limit of ω·dt per integrator (undamped oscillator; see the module docstring).
STABILITY_OMEGA_DT = {
    "euler": 2.0,
    "implicitfast": 2.0,
    "implicit": 2.0,
    "rk4": 2.0 * math.sqrt(2.0),
}

#: Tolerance on |R| − 1 in the RK4 test (round-off puts undamped eigenvalues a hair off the
#: imaginary axis).
_RK4_TOLERANCE = 1e-9

#: Default fraction of the stability limit used when the step is chosen automatically
#: (room for aerodynamic stiffness and for the joint damping, which shifts the limit).
DEFAULT_SAFETY = 0.8

MJ_INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "discrete": mujoco.mjtIntegrator.mjINT_DISCRETE,
}


def stiffness_and_mass(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Joint stiffness K (diagonal, nv × nv) and the mass matrix ``mj_fullM`` at qpos0.

    The model's own hinge and slide springs only (no callback, no geometric stiffness): for
    a wing this is the linearisation of the bare wing about the straight configuration
    without gravity. Free and ball joints (a flying body) carry no spring: their rows are 0.
    """
    k = np.zeros(model.nv)
    springs = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    for j in range(model.njnt):
        if int(model.jnt_type[j]) in springs:
            k[model.jnt_dofadr[j]] = model.jnt_stiffness[j]
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return np.diag(k), mass


def omega_max_rad_s(model: mujoco.MjModel) -> float:
    """Highest undamped natural frequency of the joint chain, rad/s."""
    K, M = stiffness_and_mass(model)
    return float(math.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True)[-1]))


def continuous_matrix(model: mujoco.MjModel) -> np.ndarray:
    """A = [[0, I], [−M⁻¹K, −M⁻¹D]] of the bare chain at qpos0 (joint springs and dampers)."""
    K, M = stiffness_and_mass(model)
    nv = model.nv
    D = np.diag(model.dof_damping)
    Minv_KD = np.linalg.solve(M, np.hstack([K, D]))
    return np.block([[np.zeros((nv, nv)), np.eye(nv)], [-Minv_KD]])


def _rk4_amplification(z: np.ndarray) -> np.ndarray:
    return np.abs(1.0 + z * (1.0 + z / 2.0 * (1.0 + z / 3.0 * (1.0 + z / 4.0))))


def stability_limit_s(model: mujoco.MjModel, integrator: str) -> float:
    """Largest stable time step of ``integrator`` on the bare chain (module docstring)."""
    omega = omega_max_rad_s(model)
    if integrator != "rk4":
        return STABILITY_OMEGA_DT[integrator] / omega
    lam = np.linalg.eigvals(continuous_matrix(model))

    def excess(h: float) -> float:
        return float(_rk4_amplification(lam * h).max() - 1.0 - _RK4_TOLERANCE)

    # first crossing on a fine geometric grid below the undamped limit, then refined
    h_hi = STABILITY_OMEGA_DT["rk4"] / omega
    grid = h_hi * np.geomspace(1e-4, 1.0, 400)
    bad = [h for h in grid if excess(h) > 0.0]
    if not bad:
        return h_hi
    k = int(np.searchsorted(grid, bad[0]))
    if k == 0:
        return float(grid[0])
    return float(scipy.optimize.brentq(excess, grid[k - 1], grid[k], xtol=1e-6 * grid[k]))


def nice_floor(x: float) -> float:
    """The largest number 1, 2 or 5 × 10^k not above ``x`` (readable time steps)."""
    if not (x > 0.0 and math.isfinite(x)):
        raise ArgumentError("timestep_s", x, "a positive finite number")
    exp = math.floor(math.log10(x))
    for mant in (5.0, 2.0, 1.0):
        v = mant * 10.0**exp
        if v <= x * (1.0 + 1e-12):
            return float(f"{v:.12g}")
    return float(f"{10.0 ** (exp - 1) * 5.0:.12g}")


def _choose(
    model: mujoco.MjModel,
    integrator: str,
    timestep_s: float | None,
    source: str,
    safety: float,
) -> tuple[str, float, float]:
    allowed = ("auto", *STABILITY_OMEGA_DT)

    def error(field: str, value: object, what: str) -> Exception:
        if source == _ARGS:
            return ArgumentError(field.removeprefix("model."), value, what)
        return ConfigError(source, field, value, what)

    if integrator not in allowed:
        raise error("model.integrator", integrator, f"one of {allowed}")
    if not 0.0 < safety <= 1.0:
        raise ArgumentError("safety", safety, "a fraction in (0, 1]")
    name = "euler" if integrator == "auto" else integrator
    omega = omega_max_rad_s(model)
    limit = stability_limit_s(model, name)
    if timestep_s is None:
        return name, nice_floor(safety * limit), omega
    if not timestep_s <= limit:
        raise error(
            "model.timestep_s",
            timestep_s,
            f"a step below the {name} stability limit {limit:.4g} s "
            f"(ω_max = {omega:.5g} rad/s; see avc_mj.mj.integrator)",
        )
    return name, float(timestep_s), omega


def choose_timestep(
    model_or_wingmodel: Any, integrator: str = "auto", safety: float = DEFAULT_SAFETY
) -> tuple[str, float, float]:
    """Integrator and time step for a wing model.

    Parameters
    ----------
    model_or_wingmodel : mujoco.MjModel or avc_mj.mj.build.WingModel
        A hinge-chain model. With a ``WingModel`` the wing file's ``model.integrator`` and
        ``model.timestep_s`` are honoured (the argument ``integrator`` overrides the file's
        integrator when it is not ``"auto"``).
    integrator : str
        ``"auto"`` (→ ``"euler"``, see the module docstring), ``"euler"``,
        ``"implicitfast"``, ``"implicit"`` or ``"rk4"``.
    safety : float
        Fraction of the stability limit used for an automatic step; the result is rounded
        down to 1, 2 or 5 × 10^k s.

    Returns
    -------
    (integrator_name, dt_s, omega_max_rad_s)

    Raises
    ------
    ConfigError
        Unknown integrator, or a file time step above the stability limit.
    """
    if isinstance(model_or_wingmodel, mujoco.MjModel):
        return _choose(model_or_wingmodel, integrator, None, _ARGS, safety)
    wing = model_or_wingmodel.wing
    name = integrator if integrator != "auto" else wing.model.integrator
    return _choose(model_or_wingmodel.model, name, wing.model.timestep_s, wing.source, safety)


def apply_timestep(spec: mujoco.MjSpec, wing: Any) -> tuple[str, float, float]:
    """Compile ``spec``, choose the step for ``wing``'s settings and write it to the spec."""
    model = spec.compile()
    name, dt, omega = _choose(
        model, wing.model.integrator, wing.model.timestep_s, wing.source, DEFAULT_SAFETY
    )
    spec.option.timestep = dt
    spec.option.integrator = MJ_INTEGRATORS[name]
    return name, dt, omega


@contextlib.contextmanager
def temporary_options(
    model: mujoco.MjModel, timestep_s: float, integrator: str | None = None
) -> Iterator[mujoco.MjModel]:
    """Set ``model.opt.timestep`` (and the integrator) for a block, restored on exit.

    The model itself is changed, not a copy: a process-global ``mjcb_passive`` callback
    (aerodynamics) may recognise its model by address and would skip a copy.
    """
    saved = (model.opt.timestep, model.opt.integrator)
    model.opt.timestep = timestep_s
    if integrator is not None:
        model.opt.integrator = MJ_INTEGRATORS[integrator]
    try:
        yield model
    finally:
        model.opt.timestep, model.opt.integrator = saved


def discrete_map(model: mujoco.MjModel, integrator: str, dt_s: float) -> np.ndarray:
    """The one-step transition matrix of the bare model at qpos0, qvel = 0.

    ``mjd_transitionFD`` for the MuJoCo integrators it supports; for ``rk4`` (which it does
    not support) the RK4 map of the linear system, Σ_{k≤4} (A dt)^k / k!, with A from the
    joint stiffness, joint damping and ``mj_fullM``.
    """
    if integrator not in MJ_INTEGRATORS:
        raise ArgumentError("integrator", integrator, f"one of {tuple(MJ_INTEGRATORS)}")
    if integrator == "rk4":
        h = continuous_matrix(model) * dt_s
        out, term = np.eye(2 * model.nv), np.eye(2 * model.nv)
        for k in range(1, 5):
            term = term @ h / k
            out = out + term
        return out
    with temporary_options(model, dt_s, integrator) as m:
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        A = np.zeros((2 * m.nv + m.na, 2 * m.nv + m.na))
        mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    return A


def mode_damping(
    model: mujoco.MjModel, integrator: str, dt_s: float, omega_rad_s: np.ndarray
) -> np.ndarray:
    """Damping ratio of each given mode in the discrete map of ``integrator`` at ``dt_s``.

    Each discrete eigenvalue z is turned into s = log(z)/dt and the one whose |s| is
    nearest each ω is taken; returns ζ = −Re s / |s|. Compare with the continuous-time ζ
    (zero for a model without structural damping) to get the integrator's own damping.
    """
    z = np.linalg.eigvals(discrete_map(model, integrator, dt_s))
    s = np.log(z.astype(complex)) / dt_s
    s = s[s.imag > 0]
    out = []
    for w in np.atleast_1d(omega_rad_s):
        k = int(np.argmin(np.abs(np.abs(s) - w)))
        out.append(-s[k].real / abs(s[k]))
    return np.array(out)


#: Steps per period of the fastest mode the design model keeps: the accuracy cap of
#: :func:`spectral_timestep` (numerical: Euler's phase error per step is O((ω dt)²)).
STEPS_PER_RETAINED_PERIOD = 20

#: Finite-difference step of ``mjd_transitionFD`` in :func:`spectral_radius` (numerical).
_FD_EPS = 1e-6


def spectral_radius(model: mujoco.MjModel, data: mujoco.MjData, dt_s: float) -> float:
    """Spectral radius of MuJoCo's one-step map at ``data`` with the step ``dt_s``.

    ``mjd_transitionFD`` runs the whole pipeline, so an installed aerodynamic callback (and
    the implicit treatment of the joint damping) is part of the map.
    """
    nx = 2 * model.nv + model.na
    A = np.zeros((nx, nx))
    with temporary_options(model, dt_s):
        mujoco.mjd_transitionFD(model, data, _FD_EPS, True, A, None, None, None)
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def spectral_timestep(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    periods_s: tuple[float, ...] = (),
    omega_retained_rad_s: float | None = None,
    cap_s: float = np.inf,
    safety: float = DEFAULT_SAFETY,
) -> tuple[float, float]:
    """A time step from the step's own stability, with an accuracy cap.

    The largest step whose one-step map (with whatever callback is installed, e.g. the
    aerodynamics at the run's speed) has spectral radius <= 1 is found by a geometric scan
    upward from the bare chain's 2/ω_max limit and refined by ``brentq``; ``safety`` of it is
    capped by :data:`STEPS_PER_RETAINED_PERIOD` steps per period of ``omega_retained_rad_s``
    and by ``cap_s`` (e.g. the lag states' rate limit), then shortened to divide every
    period in ``periods_s`` (control and sample periods) a whole number of times.

    Returns
    -------
    (dt_s, stability_limit_s)
    """
    h0 = stability_limit_s(model, mujoco.mjtIntegrator(model.opt.integrator).name.lower()[6:])
    tol = 1e-9

    def excess(h: float) -> float:
        return spectral_radius(model, data, h) - 1.0 - tol

    grid = h0 * np.geomspace(1.0, 16.0, 25)
    limit = float(grid[-1])
    for lo, hi in zip(grid[:-1], grid[1:], strict=True):
        if excess(hi) > 0.0:
            limit = (
                float(scipy.optimize.brentq(excess, lo, hi, xtol=1e-3 * lo))
                if excess(lo) <= 0.0
                else float(lo)
            )
            break
    dt = safety * limit
    if omega_retained_rad_s:
        dt = min(dt, 2.0 * math.pi / (omega_retained_rad_s * STEPS_PER_RETAINED_PERIOD))
    dt = min(dt, cap_s)
    if periods_s:
        ns = [round(p * 1e9) for p in periods_s if p and p > 0.0]
        if ns:
            common = math.gcd(*ns) * 1e-9  # every period is a whole multiple of this
            dt = common / math.ceil(common / dt - 1e-9)
    return float(dt), limit
