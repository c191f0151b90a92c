"""Steps per second of the bare wing and of the wing with the aerodynamic callback + a gust.

Part 1 (as before): bare vs quasi-steady callback on the same model (thesis UAV wing), per
segment count and integrator; the numpy reference kernel ("python") is shown once.

Part 2: quasi-steady vs unsteady strip theory (lag states in ``act``, fused kernel in
``mjcb_act_dyn``), Euler, same time step for both. Printed per segment count: the steps/s
of the bare, quasi-steady and unsteady models, the cost of each callback per step
(1/rate − 1/bare, µs) and their ratio unsteady/quasi-steady (target <= 1.3). Best of
``--repeat`` interleaved measurements (the machine is shared).

    python benchmarks/aero_callback.py [--seconds 2] [--repeat 3] [--part 1|2|both]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import mujoco

from avc_mj.config.wing import load_wing
from avc_mj.mj.aero_callback import AeroCallback
from avc_mj.mj.build import build_wing
from avc_mj.mj.callbacks import installed
from avc_mj.mj.integrator import choose_timestep
from avc_mj.mj.unsteady import add_lag_states
from avc_mj.mj.unsteady_callback import UnsteadyAeroCallback
from avc_mj.physics.gusts import OneMinusCosine

WING = Path(__file__).resolve().parent.parent / "scenarios" / "wings" / "thesis_uav_wing.toml"


def rate(m: mujoco.MjModel, d: mujoco.MjData, seconds: float) -> float:
    mujoco.mj_step(m, d)  # warm-up (and JIT for the numba kernel)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(500):
            mujoco.mj_step(m, d)
        n += 500
    return n / (time.perf_counter() - t0)


def part_bare_vs_quasi_steady(seconds: float) -> None:
    wing = load_wing(WING)
    speed = wing.aero.speed_m_s
    gust = OneMinusCosine(10.0, 1.0, speed_m_s=speed)
    print(
        f"{'segments':>8} {'integrator':>12} {'dt s':>9} {'bare steps/s':>13} "
        f"{'aero steps/s':>13} {'ratio':>6}  kernel"
    )
    for segments in (16, 32):
        wm = build_wing(wing, segments)
        for integ in ("euler", "implicitfast", "rk4"):
            m = wm.model
            _, dt, _ = choose_timestep(wm, integ)  # each integrator at its own stable step
            m.opt.timestep = dt
            m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integ.upper()}")
            backends = ("numba", "python") if (segments, integ) == (16, "euler") else ("numba",)
            for backend in backends:
                bare = rate(m, mujoco.MjData(m), seconds)
                cb = AeroCallback(wm, wing.aero, gust=gust.velocity_m_s, backend=backend)
                with installed(cb):
                    aero = rate(m, mujoco.MjData(m), seconds)
                print(
                    f"{segments:>8} {integ:>12} {m.opt.timestep:>9.2e} {bare:>13.0f} "
                    f"{aero:>13.0f} {bare / aero:>6.2f}  {backend}"
                )


def part_quasi_steady_vs_unsteady(seconds: float, repeat: int) -> None:
    wing = load_wing(WING)
    params = replace(wing.aero, theory="unsteady")
    gust = OneMinusCosine(10.0, 1.0, speed_m_s=params.speed_m_s).velocity_m_s
    print(
        f"{'segments':>8} {'dt s':>9} {'bare/s':>9} {'quasi/s':>9} {'unst/s':>9} "
        f"{'quasi µs':>9} {'unst µs':>9} {'ratio':>6}"
    )
    for segments in (16, 32):
        wq = build_wing(wing, segments)
        wu = add_lag_states(wq, params)
        dt = min(wq.model.opt.timestep, wu.model.opt.timestep)
        for m in (wq.model, wu.model):
            m.opt.timestep = dt
            m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        cq = AeroCallback(wq, wing.aero, gust=gust)
        cu = UnsteadyAeroCallback(wu, params, gust=gust)
        best = {"bare": 0.0, "bare_u": 0.0, "quasi": 0.0, "unsteady": 0.0}
        for _ in range(repeat):
            best["bare"] = max(best["bare"], rate(wq.model, mujoco.MjData(wq.model), seconds))
            best["bare_u"] = max(best["bare_u"], rate(wu.model, mujoco.MjData(wu.model), seconds))
            with installed(cq):
                best["quasi"] = max(best["quasi"], rate(wq.model, mujoco.MjData(wq.model), seconds))
            with installed(cu):
                best["unsteady"] = max(
                    best["unsteady"], rate(wu.model, mujoco.MjData(wu.model), seconds)
                )
        cost_q = 1e6 * (1 / best["quasi"] - 1 / best["bare"])
        cost_u = 1e6 * (1 / best["unsteady"] - 1 / best["bare_u"])
        print(
            f"{segments:>8} {dt:>9.2e} {best['bare']:>9.0f} {best['quasi']:>9.0f} "
            f"{best['unsteady']:>9.0f} {cost_q:>9.2f} {cost_u:>9.2f} {cost_u / cost_q:>6.2f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--part", choices=("1", "2", "both"), default="both")
    args = ap.parse_args()
    if args.part in ("1", "both"):
        part_bare_vs_quasi_steady(args.seconds)
    if args.part in ("2", "both"):
        part_quasi_steady_vs_unsteady(args.seconds, args.repeat)


if __name__ == "__main__":
    main()
