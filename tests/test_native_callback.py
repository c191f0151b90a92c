"""The native aero callback (compiled MuJoCo hooks, :mod:`avc_mj.mj.native_callback`)
against the Python callback it replaces, which stays the reference.

Tolerances: the native path runs the same kernel on the same inputs, so the generalized
forces, ``act_dot`` and a short run agree to rounding; 1e-12 relative to the largest value
leaves three orders of magnitude for the different summation of a compiled and an
interpreted kernel (measured ~1e-15). The gust table equals the gust function at grid nodes
to 1e-15 (a sum of steps misses ``k·dt`` by rounding), and between nodes it is within the
linear-interpolation bound h²/8·max|g''|.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from conftest import WINGS
from test_composition import _on_a_heaving_body

from avc_mj.config.wing import load_wing
from avc_mj.mj.build import build_wing
from avc_mj.mj.callbacks import installed
from avc_mj.mj.native_callback import REGISTRY, NativeAeroCallback, gust_lookup
from avc_mj.mj.native_data import FIELD, POINTER_FIELDS, data_offsets, model_timestep_offset
from avc_mj.mj.sim import SimOptions, simulate
from avc_mj.mj.unsteady import add_lag_states
from avc_mj.mj.unsteady_callback import BACKEND_ENV, NativeUnsteadyAeroCallback, make_callback
from avc_mj.physics.gusts import OneMinusCosine

THEORIES = ("quasi_steady", "unsteady")
#: ... and the unsteady theory with the five-term Küssner fit (two gust terms integrated
#: exactly for a held gust: the compiled hook reads the step from mjModel).
WITH_MINIMAX5 = (*THEORIES, "unsteady_minimax5")
TOL = 1e-12


def _wing(theory: str, carrier: bool, segments: int = 8):
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    if theory == "unsteady_minimax5":
        params = replace(wing.aero, theory="unsteady", kussner="minimax5")
    else:
        params = replace(wing.aero, theory=theory)
    wm = _on_a_heaving_body(wing, segments, "w_") if carrier else build_wing(wing, segments)
    if params.unsteady:
        wm = add_lag_states(wm, params)
    return wm, params


def _moving(m: mujoco.MjModel, t_s: float, seed: int = 3) -> mujoco.MjData:
    rng = np.random.default_rng(seed)
    d = mujoco.MjData(m)
    d.qpos[:] = rng.normal(scale=0.03, size=m.nq)
    d.qvel[:] = rng.normal(scale=0.3, size=m.nv)
    d.act[:] = rng.normal(scale=0.01, size=m.na)
    d.ctrl[:] = 0.0
    d.time = t_s
    return d


def _forces(cb, m: mujoco.MjModel, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    with installed(cb):
        mujoco.mj_forward(m, d)
    return d.qfrc_passive.copy(), d.act_dot.copy()


def test_data_offsets_are_the_fields_the_bindings_see() -> None:
    """On the wing's own MjData (not a probe), the word at each offset holds the address of
    the array the bindings expose, and ``time`` reads back what was set."""
    wm, _ = _wing("unsteady", carrier=True)
    d = mujoco.MjData(wm.model)
    d.time = 0.123
    off = data_offsets()
    for name in POINTER_FIELDS:
        word = ctypes.c_int64.from_address(d._address + int(off[FIELD[name]])).value
        assert word == getattr(d, name).ctypes.data, name
    t = ctypes.c_double.from_address(d._address + int(off[FIELD["time"]])).value
    assert t == 0.123
    # the model's step, read by the compiled hook for the exact gust-state update
    wm.model.opt.timestep = 0.000321
    step = ctypes.c_double.from_address(wm.model._address + model_timestep_offset()).value
    assert step == 0.000321


@pytest.mark.parametrize("theory", WITH_MINIMAX5)
@pytest.mark.parametrize("carrier", [False, True], ids=["clamped", "moving_carrier"])
def test_native_forces_equal_the_python_callback(theory: str, carrier: bool) -> None:
    """Generalized forces (every dof, the carrier's included) and act_dot of the compiled
    hook equal those of the interpreted kernel at a moving state inside a gust (1e-12)."""
    wm, params = _wing(theory, carrier)
    m = wm.model
    gust = OneMinusCosine(2.0, 1.0, speed_m_s=params.speed_m_s).velocity_m_s
    t = 37 * m.opt.timestep  # a step time inside the gust
    native = make_callback(wm, params, gust=gust, backend="native", horizon_s=1.0)
    python = make_callback(wm, params, gust=gust, backend="python")
    assert isinstance(native, NativeUnsteadyAeroCallback if params.unsteady else NativeAeroCallback)
    qn, an = _forces(native, m, _moving(m, t))
    qp, ap = _forces(python, m, _moving(m, t))
    bare = _moving(m, t)
    mujoco.mj_forward(m, bare)  # no callback: spring and damper only
    qbare = bare.qfrc_passive
    assert np.abs(qp - qbare).max() > 1e-3 * np.abs(qp).max()  # the loads are there
    assert np.abs(qn - qp).max() <= TOL * np.abs(qp).max()
    if params.unsteady:
        assert np.abs(ap).max() > 0.0
        assert np.abs(an - ap).max() <= TOL * np.abs(ap).max()
    assert not REGISTRY.any()  # the row is freed on leaving
    # the per-strip state on demand: θ, θ̇, ẇ, w_g, lift, moment as the Python callback logs
    state = native.strip_state(_moving(m, t))
    assert np.abs(state - python.state).max() <= TOL * np.abs(python.state).max()


@pytest.mark.parametrize("theory", WITH_MINIMAX5)
def test_short_run_equals_the_python_callback_run(theory: str, monkeypatch) -> None:
    """:func:`simulate` (the runs' loop) with the native default and with the Python
    callback ($AVC_MJ_AERO_CALLBACK=python) through a gust: the same record (1e-12)."""
    wm, params = _wing(theory, carrier=False)
    gust = OneMinusCosine(2.0, 1.0, speed_m_s=params.speed_m_s)
    records = {}
    for backend in ("native", "python"):
        monkeypatch.setenv(BACKEND_ENV, backend)
        rec = simulate(wm, SimOptions(0.15), aero=params, gust=gust)
        assert rec.status == "completed"
        records[backend] = rec
    for sig in ("tip_w_m", "tip_theta_rad", "root_bending_nm", "root_torque_nm"):
        a, b = records["native"].signal(sig), records["python"].signal(sig)
        assert np.abs(b).max() > 0.0
        assert np.abs(a - b).max() <= TOL * np.abs(b).max(), sig


def test_gust_table_reproduces_the_gust() -> None:
    """At every step time the table returns the gust function's value (1e-15 of its peak);
    between nodes the error stays under h²/8·max|g''| (linear interpolation); after the
    horizon the last value is held."""
    wm, params = _wing("quasi_steady", carrier=False)
    u, h_m = 1.0, 2.0
    gust = OneMinusCosine(h_m, u, speed_m_s=params.speed_m_s)
    horizon = 0.5
    cb = make_callback(wm, params, gust=gust.velocity_m_s, backend="native", horizon_s=horizon)
    dt = wm.model.opt.timestep
    t, times = 0.0, []
    while t <= horizon:  # d.time is a sum of steps
        times.append(t)
        t += dt
    times = np.array(times)
    table = np.array([cb.gust_at(x) for x in times])
    exact = gust.velocity_m_s(times)
    assert exact.max() > 0.5 * u
    assert np.abs(table - exact).max() <= 1e-15 * u * 10
    mid = times[:-1] + 0.37 * dt
    period = 2.0 * h_m / params.speed_m_s
    bound = dt**2 / 8.0 * 0.5 * u * (2.0 * math.pi / period) ** 2
    err = np.abs(np.array([cb.gust_at(x) for x in mid]) - gust.velocity_m_s(mid))
    assert err.max() <= bound
    assert err.max() > 0.0  # interpolated, not evaluated
    last = cb._gust_table[-1]
    assert gust_lookup(cb._gust_table, 10.0 * horizon) == last
    # under RK4 the stages sit at half steps: those are nodes too
    wm.model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    cb.bind_gust()
    half = times[:-1] + 0.5 * dt
    err = np.abs(np.array([cb.gust_at(x) for x in half]) - gust.velocity_m_s(half))
    assert err.max() <= 1e-15 * u * 10


def test_native_and_python_callbacks_on_two_models_at_once() -> None:
    """A native and a Python callback on two models in one process: the hook falls back to
    the Python dispatcher (which enters the native callback's kernel from Python), each
    model gets its own loads, bit for bit as alone; the native hook returns after."""
    wq, pq = _wing("quasi_steady", carrier=False)
    wc, pc = _wing("quasi_steady", carrier=True)
    native = make_callback(wq, pq, backend="native")
    python = make_callback(wc, pc, backend="python")
    alone_q, _ = _forces(native, wq.model, _moving(wq.model, 0.0))
    alone_c, _ = _forces(python, wc.model, _moving(wc.model, 0.0))
    with installed(native):
        hook = mujoco.get_mjcb_passive()
        with installed(python):
            dq, dc = _moving(wq.model, 0.0), _moving(wc.model, 0.0)
            mujoco.mj_forward(wq.model, dq)
            mujoco.mj_forward(wc.model, dc)
        assert mujoco.get_mjcb_passive() is hook  # native again
    assert mujoco.get_mjcb_passive() is None
    assert np.abs(dq.qfrc_passive - alone_q).max() <= TOL * np.abs(alone_q).max()
    assert np.array_equal(dc.qfrc_passive, alone_c)


@pytest.mark.parametrize("theory", THEORIES)
def test_rollout_threads_equal_serial_steps(theory: str) -> None:
    """``mujoco.rollout`` on two threads with the native hook (no GIL in the step) gives the
    rollouts one thread gives, bit for bit, and the Python-callback stepping to 1e-12."""
    from mujoco import rollout

    wm, params = _wing(theory, carrier=False)
    m = wm.model
    gust = OneMinusCosine(2.0, 1.0, speed_m_s=params.speed_m_s).velocity_m_s
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    starts = []
    for seed in (1, 2, 3, 4):
        d = _moving(m, 0.0, seed)
        s = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, s, spec)
        starts.append(s)
    starts = np.array(starts)
    nstep = 60
    native = make_callback(wm, params, gust=gust, backend="native", horizon_s=1.0)
    with installed(native):
        one, _ = rollout.rollout(m, mujoco.MjData(m), starts, nstep=nstep)
        two, _ = rollout.rollout(m, [mujoco.MjData(m), mujoco.MjData(m)], starts, nstep=nstep)
    assert np.array_equal(one, two)
    python = make_callback(wm, params, gust=gust, backend="numba")
    with installed(python):
        ref, _ = rollout.rollout(m, mujoco.MjData(m), starts, nstep=nstep)
    assert np.abs(one - ref).max() <= TOL * np.abs(ref).max()


def test_native_needs_a_horizon_with_a_gust() -> None:
    """A gust without a horizon cannot be tabulated: the native class refuses it, and the
    default backend then enters the compiled kernel from Python instead."""
    from avc_mj.core.errors import ArgumentError

    wm, params = _wing("quasi_steady", carrier=False)
    with pytest.raises(ArgumentError):
        NativeAeroCallback(wm, params, gust=lambda t: 0.1)
    cb = make_callback(wm, params, gust=lambda t: 0.1)
    assert not getattr(cb, "native", False)
