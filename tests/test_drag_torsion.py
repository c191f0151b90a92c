"""The steady drag on a bent wing, in the modal model (the MuJoCo chain has it by
construction, being geometrically exact).

Found by comparing the models: at cd0 = 0 the thesis UAV wing's divergence speed is the
same in both (37.148 m/s, the closed form π²GJ/(4L²c e a) gives 37.154); at cd0 = 0.01
MuJoCo's was 3.9 % lower. Two terms, both first order in the deflection under the drag
preload: the lateral-torsional coupling of the drag's in-plane bending moment
(:func:`avc_mj.modal.aero.drag_torsion_stiffness`) and the root torque of the drag acting
at the bent wing's height (:func:`avc_mj.modal.linear_campaign.drag_root_rows`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import WINGS

from avc_mj.config.wing import load_wing
from avc_mj.mj.build import build_wing
from avc_mj.mj.callbacks import installed
from avc_mj.mj.linearize import linearize
from avc_mj.mj.unsteady import add_lag_states
from avc_mj.mj.unsteady_callback import make_callback
from avc_mj.modal.aero import drag_torsion_stiffness
from avc_mj.modal.linear_campaign import aeroelastic_root_state_space
from avc_mj.modal.model import ModalModel


def _dc(ss, output: str) -> float:
    A, B, C, D = (np.asarray(x) for x in (ss.A, ss.B, ss.C, ss.D))
    i, j = list(ss.output_labels).index(output), list(ss.input_labels).index("w_gust")
    return float(-C[i] @ np.linalg.solve(A, B[:, j]) + D[i, j])


@pytest.fixture(scope="module")
def gains():
    """Static gust gains (per m/s) of tip twist and root torque, both models, at the
    wing's 25 m/s (unsteady theory), with the file's drag and without it."""
    out = {}
    for cd0 in (0.0, 0.01):
        wing = load_wing(WINGS / "thesis_uav_wing.toml", overrides={"aero": {"cd0": cd0}})
        modal = aeroelastic_root_state_space(ModalModel(wing, 8, 8), wing.aero)
        wm = add_lag_states(build_wing(wing, 32), wing.aero)
        with installed(make_callback(wm, wing.aero)):
            mj = linearize(wm)
        for name, ss in (("modal", modal), ("mujoco", mj)):
            out[name, cd0] = {o: _dc(ss, o) for o in ("tip_theta", "root_T", "root_M")}
    return out


def test_drag_moves_the_static_response_and_both_models_follow(gains):
    """The drag raises the static tip twist by 5 % and the root torque by 12 %; the modal
    model with the two terms follows MuJoCo within 1.5 % (its own mode/segment convergence,
    the same gap as at cd0 = 0)."""
    for out in ("tip_theta", "root_T", "root_M"):
        for cd0 in (0.0, 0.01):
            m, j = gains["modal", cd0][out], gains["mujoco", cd0][out]
            print(f"{out} cd0 {cd0}: modal {m:.5g} mujoco {j:.5g} ({100 * (m / j - 1):+.2f} %)")
            assert m == pytest.approx(j, rel=0.015)
    effect = gains["mujoco", 0.01]["root_T"] / gains["mujoco", 0.0]["root_T"] - 1.0
    assert effect > 0.1  # without the terms the models part by this much: the test can fail
    assert gains["mujoco", 0.01]["tip_theta"] / gains["mujoco", 0.0]["tip_theta"] - 1 > 0.04


def test_drag_torsion_stiffness_is_symmetric_and_vanishes_without_drag():
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    model = ModalModel(wing, 4, 4)
    k = drag_torsion_stiffness(model, wing.aero)
    assert np.allclose(k, k.T, rtol=0, atol=1e-14 * np.abs(k).max())
    assert np.abs(k[:4, 4:]).max() > 0.0 and np.all(k[:4, :4] == 0) and np.all(k[4:, 4:] == 0)
    no_drag = dataclasses.replace(wing.aero, cd0=0.0)
    assert np.all(drag_torsion_stiffness(model, no_drag) == 0.0)
