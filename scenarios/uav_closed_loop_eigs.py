"""Open- vs closed-loop eigenvalues of the thesis UAV wing (the analogue of thesis Table 4.3).

Designs the controllers of ``uav_gust_1cos.toml`` on its linear aeroelastic design model
(2 bending + 2 torsion modes at the wing file's 25 m/s, unsteady) and prints the eigenvalues
with their damping ratios (continuous time, no saturation, no sampling; with a Kalman filter
in the loop: the sampled loop at the control period, as ln z / T).

    python scenarios/uav_closed_loop_eigs.py [SCENARIO.toml]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from avc_mj.modal.aero import aeroelastic_state_space
from avc_mj.modal.model import ModalModel
from avc_mj.runs.control_setup import linear_eigenvalues, make_controller
from avc_mj.runs.scenario import load_scenario

HERE = Path(__file__).resolve().parent


def main(path: str) -> None:
    sc = load_scenario(path)
    rows: dict[str, list[complex]] = {}
    for v in sc.variants:
        wing = sc.wing_for(v)
        design = ModalModel(wing, sc.design_bending_modes, sc.design_torsion_modes)
        plant = (
            aeroelastic_state_space(design, wing.aero, sc.spanwise)
            if sc.aero and sc.design_with_aero
            else design.state_space()
        )
        ctrl = make_controller(v.controller, design, plant)
        eig = linear_eigenvalues(ctrl, plant)
        rows.setdefault("open loop", eig["open_loop"])
        if "closed_loop" in eig:
            rows[v.name] = eig["closed_loop"]
    names = list(rows)
    print(f"{sc.name}: eigenvalues (upper half-plane and real), ζ = −Re λ / |λ|")
    print(" | ".join(f"{n:^28}" for n in names))
    cols = [[z for z in rows[n] if z.imag >= 0] for n in names]
    for i in range(max(len(c) for c in cols)):
        cells = []
        for c in cols:
            if i < len(c):
                z = c[i]
                cells.append(f"{z.real:9.4f}{z.imag:+9.4f}j ζ={-z.real / abs(z):6.4f}")
            else:
                cells.append(" " * 28)
        print(" | ".join(cells))
    lam_ol = np.array(rows["open loop"])
    for n in names[1:]:
        lam = np.array(rows[n])
        print(f"{n}: max Re λ {lam.real.max():.4f} (open loop {lam_ol.real.max():.4f})")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else str(HERE / "uav_gust_1cos.toml"))
