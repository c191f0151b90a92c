"""Flight seconds per wall second of the MuJoCo aircraft, quasi-steady vs unsteady strips.

Each theory is trimmed, started at its trim (the unsteady one with its lag states at their
steady values) and stepped with its aerodynamic callback installed for at least ``--seconds``
of wall time; the two are timed one after the other in the same process, so their ratio is
what to read (the absolute numbers depend on the machine's load).

    python benchmarks/aircraft_theories.py [--segments 16] [--seconds 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from avc_mj.config.aircraft import load_aircraft
from avc_mj.mj.aircraft import build_aircraft
from avc_mj.mj.aircraft_aero import AircraftAero
from avc_mj.mj.aircraft_trim import trim
from avc_mj.mj.callbacks import installed

REPO = Path(__file__).resolve().parent.parent
_BATCH = 200  # steps between clock reads


def rate(unsteady: bool, segments: int, seconds: float) -> tuple[float, float, int]:
    """(time step, steps per wall second, activations) of one theory."""
    cfg = load_aircraft(REPO / "scenarios/aircraft/thesis_uav.toml").with_model(segments=segments)
    ac = build_aircraft(cfg, unsteady=unsteady)
    tr = trim(ac)
    m = ac.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.ctrl[:] = tr.qpos, tr.qvel, tr.ctrl
    if m.na:
        d.act[:] = tr.act
    with installed(AircraftAero(ac)):
        for _ in range(_BATCH):  # warm-up
            mujoco.mj_step(m, d)
        steps, start = 0, time.perf_counter()
        while True:
            for _ in range(_BATCH):
                mujoco.mj_step(m, d)
            steps += _BATCH
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
    return float(m.opt.timestep), steps / elapsed, int(m.na)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--segments", type=int, default=16)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    print(f"thesis_uav, {args.segments} segments a half-wing, mujoco {mujoco.__version__}")
    header = ("theory", "dt_s", "lag states", "steps/s", "flight s / wall s")
    print("{:<13} {:>8} {:>11} {:>10} {:>18}".format(*header))
    rows = []
    for unsteady in (False, True):
        dt, sps, na = rate(unsteady, args.segments, args.seconds)
        rows.append(dt * sps)
        name = "unsteady" if unsteady else "quasi_steady"
        print(f"{name:<13} {dt:>8.1e} {na:>11d} {sps:>10.0f} {dt * sps:>18.3f}")
    print(f"ratio quasi_steady / unsteady (flight s per wall s): {rows[0] / rows[1]:.2f}")


if __name__ == "__main__":
    main()
