"""Steps per second of the bare MuJoCo wing (no callback): segments × integrator.

Each case runs at its own stable step from :func:`avc_mj.mj.integrator.choose_timestep` and is
timed with ``time.perf_counter`` over at least ``--seconds`` of stepping (default 2 s).

    python benchmarks/step_rate.py [--wing scenarios/wings/thesis_uav_wing.toml] [--seconds 2]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from avc_mj.config.wing import load_wing
from avc_mj.mj.build import build_wing
from avc_mj.mj.integrator import MJ_INTEGRATORS, choose_timestep

REPO = Path(__file__).resolve().parent.parent
SEGMENTS = (16, 32)
INTEGRATORS = ("euler", "implicitfast", "rk4")
_BATCH = 1000  # steps between clock reads


def steps_per_second(model: mujoco.MjModel, seconds: float) -> float:
    """Step a perturbed wing for at least ``seconds`` of wall time; return steps/s."""
    data = mujoco.MjData(model)
    data.qpos[:] = 1e-4 * np.random.default_rng(0).standard_normal(model.nq)
    for _ in range(_BATCH):  # warm-up
        mujoco.mj_step(model, data)
    steps = 0
    start = time.perf_counter()
    while True:
        for _ in range(_BATCH):
            mujoco.mj_step(model, data)
        steps += _BATCH
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            break
    if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
        raise RuntimeError("the wing diverged during the benchmark (step above the limit?)")
    return steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wing", default=str(REPO / "scenarios/wings/thesis_uav_wing.toml"))
    parser.add_argument("--seconds", type=float, default=2.0)
    args = parser.parse_args()
    wing = load_wing(args.wing)
    print(f"wing: {wing.name}, bare (no callback), mujoco {mujoco.__version__}")
    header = ("segments", "integrator", "dt_s", "steps/s", "sim s / wall s")
    print("{:>8}  {:<12} {:>9}  {:>10}  {:>14}".format(*header))
    for n in SEGMENTS:
        wm = build_wing(wing, n)
        for name in INTEGRATORS:
            _, dt, _ = choose_timestep(wm.model, name)
            wm.model.opt.integrator = MJ_INTEGRATORS[name]
            wm.model.opt.timestep = dt
            rate = steps_per_second(wm.model, args.seconds)
            print(f"{n:>8}  {name:<12} {dt:>9.1e}  {rate:>10.0f}  {rate * dt:>14.2f}")


if __name__ == "__main__":
    main()
