"""Load a wing, build both models, and compare their first natural frequencies.

Run: ``python examples/wing_models.py [WING.toml]`` (default: the thesis UAV half-wing).
"""

from __future__ import annotations

import sys

import numpy as np

from avc_mj.config.wing import load_wing
from avc_mj.data import wings_dir
from avc_mj.mj.build import build_wing
from avc_mj.mj.linearize import linearize
from avc_mj.modal.model import ModalModel


def main(path: str | None = None) -> dict[str, list[float]]:
    wing = load_wing(path or wings_dir() / "thesis_uav_wing.toml")
    modal = ModalModel(wing, bending_modes=8, torsion_modes=8)  # Galerkin assumed modes
    modal_ss = modal.state_space()  # control.StateSpace, named states q[i], qdot[i]
    wm = build_wing(wing, segments=16)  # MuJoCo hinge chain built with MjSpec
    mujoco_ss = linearize(wm)  # mjd_transitionFD, named states qpos[...], qvel[...]

    def lowest(ss, n=4):
        w = np.abs(np.linalg.eigvals(ss.A))
        return sorted({round(float(x), 6) for x in w})[:n]

    out = {"modal_rad_s": lowest(modal_ss), "mujoco_rad_s": lowest(mujoco_ss)}
    print(f"{wing.name}: first natural frequencies (|eigenvalue|, rad/s)")
    for a, b in zip(out["modal_rad_s"], out["mujoco_rad_s"], strict=True):
        print(f"  modal {a:10.4f}   MuJoCo {b:10.4f}   difference {100 * (b / a - 1):+.3f} %")
    inputs, outputs = list(modal_ss.input_labels), list(modal_ss.output_labels)
    print(f"inputs: {inputs[:3]} ... outputs: {outputs[:4]} ...")
    return out


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
