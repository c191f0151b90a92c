"""Steps per second of the bare wing and of the wing with the aerodynamic callback + a gust.

Both run side by side in one process on the same model (thesis UAV wing), for each segment
count and integrator, and the ratio bare/aero is printed. The numpy reference kernel (the
same loop run by the Python interpreter, "python") is shown once for scale.

    python benchmarks/aero_callback.py [--seconds 2]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from avc_mj.config.wing import load_wing
from avc_mj.mj.aero_callback import AeroCallback, installed
from avc_mj.mj.build import build_wing
from avc_mj.mj.integrator import choose_timestep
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args()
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
                bare = rate(m, mujoco.MjData(m), args.seconds)
                cb = AeroCallback(wm, wing.aero, gust=gust.velocity_m_s, backend=backend)
                with installed(cb):
                    aero = rate(m, mujoco.MjData(m), args.seconds)
                print(
                    f"{segments:>8} {integ:>12} {m.opt.timestep:>9.2e} {bare:>13.0f} "
                    f"{aero:>13.0f} {bare / aero:>6.2f}  {backend}"
                )


if __name__ == "__main__":
    main()
