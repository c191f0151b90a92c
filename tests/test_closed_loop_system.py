"""controllers.closed_loop: the named closed-loop system of a plant and a static law."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import WINGS

from avc_mj.config.wing import load_wing
from avc_mj.controllers import LQR, LQRWeights, PiezoDamping
from avc_mj.controllers.base import ControllerDesignError
from avc_mj.controllers.closed_loop import closed_loop
from avc_mj.controllers.combine import Sum
from avc_mj.modal.model import ModalModel


@pytest.fixture(scope="module")
def plant():
    model = ModalModel(load_wing(WINGS / "thesis_uav_wing.toml"), 2, 2)
    return model, model.state_space()


def _sorted(z):
    z = np.asarray(z)
    return z[np.lexsort((z.imag, np.round(z.real, 6)))]


def test_lqr_closed_loop_has_the_riccati_eigenvalues(plant) -> None:
    model, ss = plant
    lqr = LQR.design(
        ss, weights=LQRWeights(0.05, 0.005, 1500.0), period_s=0.005, v_max_v=model.v_max_v,
        estimator="full_state",
    )  # fmt: skip
    cl = closed_loop(ss, lqr)
    np.testing.assert_allclose(
        _sorted(np.linalg.eigvals(cl.A)), _sorted(lqr.closed_loop_eigs), rtol=1e-9
    )
    assert list(cl.input_labels) == ["F_tip", "T_tip"]
    assert list(cl.output_labels) == list(ss.output_labels)
    assert cl.nstates == ss.nstates


def test_sum_of_laws_closes_on_the_summed_gain(plant) -> None:
    model, ss = plant
    pd = PiezoDamping.from_state_space(
        ss, psi=2.0, period_s=0.005, v_max_v=model.v_max_v, mass_matrix=model.M, pinv_rtol=0.01
    )
    lqr = LQR.design(
        ss, weights=LQRWeights(0.05, 0.005, 1500.0), period_s=0.005, v_max_v=model.v_max_v,
        estimator="full_state",
    )  # fmt: skip
    both = Sum([lqr, pd])
    F = lqr.K + pd.state_feedback(ss.nstates)
    A_ref = np.asarray(ss.A) - np.asarray(ss.B)[:, : model.n_patches] @ F
    np.testing.assert_allclose(
        _sorted(np.linalg.eigvals(closed_loop(ss, both).A)),
        _sorted(np.linalg.eigvals(A_ref)),
        rtol=1e-9,
    )
    # the tip-force step response of the closed loop is that of A - B F (python-control)
    t = np.linspace(0.0, 2.0, 201)
    y = closed_loop(ss, both).step_response(t, input=0).outputs[0, 0]
    assert np.isfinite(y).all() and abs(y[-1]) > 0


def test_a_dynamic_law_is_refused(plant) -> None:
    model, ss = plant

    class Filter(PiezoDamping):
        def state_feedback(self, n_states):
            return None

    law = Filter.from_state_space(ss, psi=1.0, period_s=0.005, v_max_v=model.v_max_v)
    with pytest.raises(ControllerDesignError, match="static state-feedback"):
        closed_loop(ss, law)
