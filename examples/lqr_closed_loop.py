"""Design an LQR on the patches with python-control, close the loop, and fly it in MuJoCo.

Run: ``python examples/lqr_closed_loop.py``. The same named modal plant serves the design,
the linear closed loop (``avc_mj.controllers.closed_loop``) and the MuJoCo run.
"""

from __future__ import annotations

import numpy as np

from avc_mj.bridge.modal_filter import ModalMeasurement
from avc_mj.config.wing import load_wing
from avc_mj.controllers import LQR, LQRWeights
from avc_mj.controllers.closed_loop import closed_loop
from avc_mj.data import wings_dir
from avc_mj.mj.build import build_wing
from avc_mj.mj.sim import SimOptions, simulate
from avc_mj.modal.model import ModalModel
from avc_mj.physics.gusts import TipForceHistory


def main(duration_s: float = 3.0) -> dict[str, float]:
    wing = load_wing(wings_dir() / "thesis_uav_wing.toml")
    design = ModalModel(wing, 2, 2)
    plant = design.state_space()
    lqr = LQR.design(
        plant,
        weights=LQRWeights(tip_w_m=0.05, tip_theta_rad=0.005, voltage_v=1500.0),
        period_s=0.005,
        v_max_v=design.v_max_v,
        estimator="modal_filter",
    )
    loop = closed_loop(plant, lqr)  # continuous, unsaturated, all signals named
    worst = float(np.max(np.linalg.eigvals(loop.A).real))
    print(f"closed loop: {loop.nstates} states, inputs {list(loop.input_labels)}, "
          f"max Re(eig) = {worst:.4f} 1/s")  # fmt: skip

    wm = build_wing(wing, 16)
    load = TipForceHistory(force_n=2.0, hold_s=0.5)
    runs = {}
    for name, ctrl in (("open_loop", None), ("lqr", lqr)):
        if ctrl is not None:
            ctrl.reset()
        rec = simulate(
            wm,
            SimOptions(duration_s, sample_period_s=0.005),
            name=name,
            controller=ctrl,
            measurement=ModalMeasurement(wm, design) if ctrl is not None else None,
            tip_load=load,
        )
        runs[name] = float(np.abs(rec.signal("tip_w_m")[rec.t_s > 1.0]).max())
        print(f"{name:>10}: {rec.status}, peak tip w after the release {runs[name]:.3e} m")
    return {"max_real_eig": worst, **runs}


if __name__ == "__main__":
    main()
