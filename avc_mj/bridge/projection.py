"""What joins the two models: the hinge-angle map of the assumed modes, projection of
joint-space vectors on modal coordinates, and the modal assurance criterion.

This is the only place (with :mod:`avc_mj.bridge.modal_filter`) that sees both a
:class:`~avc_mj.modal.model.ModalModel` and a :class:`~avc_mj.mj.build.WingModel`.
"""

from __future__ import annotations

import numpy as np

from avc_mj.core.errors import ArgumentError
from avc_mj.mj.build import WingModel
from avc_mj.modal.model import ModalModel


def hinge_matrix(wm: WingModel, modal: ModalModel) -> np.ndarray:
    """(nv, n) map from modal coordinates to hinge angles (dof order).

    Flap hinge j of cell [a, b]: φ_i′(b) − φ_i′(a) (the slope change over the cell);
    twist hinge j: ψ_i(b) − ψ_i(a); lag hinges have no modal counterpart (zero rows).
    """
    if abs(modal.span_m - wm.span_m) > 1e-12 * wm.span_m:
        raise ArgumentError("modal", modal.span_m, f"a modal model of span {wm.span_m}")
    e = wm.cell_edges_m
    H = np.zeros((wm.model.nv, modal.n))
    H[np.ix_(wm.flap_dof_adr, np.arange(modal.nb))] = np.diff(modal.bending_shapes(e, 1)).T
    H[np.ix_(wm.twist_dof_adr, modal.nb + np.arange(modal.nt))] = np.diff(modal.torsion_shapes(e)).T
    return H


def project_on_modal(wm: WingModel, modal: ModalModel, joint_vectors: np.ndarray) -> np.ndarray:
    """Least-squares modal coordinates q of joint-space vectors x: min ‖H q − x‖.

    ``joint_vectors`` is (nv,) or (nv, k) in dof order; returns (n,) or (n, k).
    """
    x = np.asarray(joint_vectors, dtype=float)
    if x.shape[0] != wm.model.nv:
        raise ArgumentError("joint_vectors", x.shape, f"{wm.model.nv} rows (nv)")
    return np.linalg.lstsq(hinge_matrix(wm, modal), x, rcond=None)[0]


def mac(a: np.ndarray, b: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
    """Modal assurance criterion between the columns of ``a`` and ``b``.

    MAC_ij = |a_iᵀ W b_j|² / ((a_iᵀ W a_i)(b_jᵀ W b_j)), W = ``weight`` (identity if None).
    """
    a2 = np.atleast_2d(np.asarray(a, dtype=float).T).T
    b2 = np.atleast_2d(np.asarray(b, dtype=float).T).T
    if a2.shape[0] != b2.shape[0]:
        raise ArgumentError("b", b2.shape, f"vectors of length {a2.shape[0]}")
    W = np.eye(a2.shape[0]) if weight is None else np.asarray(weight, dtype=float)
    cross = a2.T @ W @ b2
    na = np.einsum("ij,ik,kj->j", a2, W, a2)
    nb = np.einsum("ij,ik,kj->j", b2, W, b2)
    return np.abs(cross) ** 2 / np.outer(na, nb)
