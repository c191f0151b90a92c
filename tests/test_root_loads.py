"""Root loads of the modal model by force summation (issue 14, item 6).

References: a uniform 1 N/m static load on the 16 m thesis UAV wing has the exact root
shear q L = 16 N and moment q L²/2 = 128 N·m (statics of a cantilever); a static tip force
F has root moment F L. The mode-displacement values the issue quotes (104.6 / 91.1 / 87.4 /
121.4 / 127.7 N·m with 2 / 4 / 8 / 16 / 20 bending modes) are reproduced to show what
force summation replaces.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from avc_mj.config.wing import load_wing
from avc_mj.data import scenarios_dir
from avc_mj.modal.model import ModalModel

WING = scenarios_dir() / "wings" / "thesis_uav_wing.toml"
EXACT_MOMENT_NM = 128.0
EXACT_SHEAR_N = 16.0
ISSUE_DISPLACEMENT = {2: 104.6, 4: 91.1, 8: 87.4, 16: 121.4, 20: 127.7}


@pytest.fixture(scope="module")
def wing():
    return load_wing(WING)


def test_uniform_load_table(wing):
    rows = []
    for nb, quoted in ISSUE_DISPLACEMENT.items():
        m = ModalModel(wing, nb, 2)
        disp = m.static_root_loads(1.0, method="displacement")
        summ = m.static_root_loads(1.0)
        rows.append((nb, disp[1], summ[1]))
        # the issue's mode-displacement numbers, to their printed 0.1 N·m
        assert disp[1] == pytest.approx(quoted, abs=0.06)
        # force summation: exact to quadrature round-off (Gauss-Legendre on a linear integrand)
        assert summ[1] == pytest.approx(EXACT_MOMENT_NM, rel=1e-12)
        assert summ[0] == pytest.approx(EXACT_SHEAR_N, rel=1e-12)
    # the issue's requirement: within 0.5 % with 4 bending modes
    four = dict((r[0], r[2]) for r in rows)[4]
    assert abs(four / EXACT_MOMENT_NM - 1.0) < 0.005


def test_state_space_static_gain_is_exact(wing):
    """DC gain of root_M from F_tip is the span L, root_T from T_tip is 1, any mode count."""
    for nb in (2, 4):
        ss = ModalModel(wing, nb, 2).state_space(root_shear=True)
        g = control.dcgain(ss)
        out, inp = list(ss.output_labels), list(ss.input_labels)
        assert g[out.index("root_M"), inp.index("F_tip")] == pytest.approx(16.0, rel=1e-9)
        assert g[out.index("root_S"), inp.index("F_tip")] == pytest.approx(1.0, rel=1e-9)
        assert g[out.index("root_T"), inp.index("T_tip")] == pytest.approx(1.0, rel=1e-9)


def _step_root_moment(model: ModalModel, dt_s: float, n: int) -> np.ndarray:
    ss = model.state_space()
    sd = control.c2d(ss, dt_s)
    i = list(ss.input_labels).index("F_tip")
    o = list(ss.output_labels).index("root_M")
    A, B, C, D = (np.asarray(x) for x in (sd.A, sd.B, sd.C, sd.D))
    x = np.zeros(A.shape[0])
    y = np.empty(n)
    for k in range(n):
        y[k] = C[o] @ x + D[o, i]
        x = A @ x + B[:, i]
    return y


def test_dynamic_root_moment_converges(wing):
    """1 N tip-force step: the 4-mode peak root moment is within 0.5 % of 20 modes.

    Mode displacement with 4 modes is 30 % low on the same response (the table in
    docs/campaigns.md); the reference is the 20-mode force-summation response.
    """
    ref = _step_root_moment(ModalModel(wing, 20, 2), 0.002, 1500)
    four = _step_root_moment(ModalModel(wing, 4, 2), 0.002, 1500)
    assert four.max() == pytest.approx(ref.max(), rel=0.005)
    # pointwise: the 20-mode model carries higher modes the 4-mode one cannot (2.7 % measured)
    assert np.max(np.abs(four - ref)) < 0.03 * ref.max()


def test_root_patch_induces_root_moment(wing):
    """A static voltage on the root patch: the elastic root moment is its induced moment
    m_b V (statics: no external load, so the reaction is zero and EI w″(0) = m_b V);
    mode displacement approaches it slowly (30 modes: within 15 %)."""
    m = ModalModel(wing, 30, 30)
    q = np.linalg.solve(m.K, m.Eu[:, 0])
    mb = m.actions.bending_nm_per_v[0]
    assert m.root_rows.voltage[1, 0] == pytest.approx(mb, rel=1e-12)
    assert m.c_root_moment @ q == pytest.approx(mb, rel=0.15)
