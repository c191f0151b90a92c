"""Balanced truncation of a stable linear model for the campaign's linear screen.

The screen's modal model needs many assumed modes for its closed loop to converge (the
patches' moment jumps at their ends), but the map from its inputs (gust, voltages) to the
signals the screen uses (loads, tip motion, patch sensors, the static feedback's
combinations) has few significant Hankel singular values. The square-root method
(Laub, Heath, Paige & Ward, IEEE TAC 32(2), 1987; Antoulas, "Approximation of
Large-Scale Dynamical Systems", SIAM 2005, Sec. 7.1) keeps the states whose Hankel singular
values exceed ``rtol`` × the largest, on a model whose inputs and outputs are scaled to
unit size (:func:`balance`), so that the error bound ||G − G_r||_∞ <= 2 Σ_{discarded} σ_i
of the scaled model holds channel by channel relative to each channel's size.
python-control's ``balred`` needs Slycot; the Gramians here come from
:func:`scipy.linalg.solve_continuous_lyapunov`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass(frozen=True)
class Balancing:
    """The square-root balancing of a stable model: Hankel singular values and the factors
    from which :meth:`truncate` builds the projection of any order."""

    hankel_singular_values: np.ndarray  # (n,) of the scaled model, descending
    _z: np.ndarray
    _yt: np.ndarray
    _lp: np.ndarray
    _lq: np.ndarray

    def order_for(self, rtol: float) -> int:
        """States with Hankel singular values above ``rtol`` × the largest."""
        if not 0.0 < rtol < 1.0:
            raise ValueError(f"rtol {rtol} must lie in (0, 1)")
        s = self.hankel_singular_values
        return int(np.count_nonzero(s > rtol * s[0]))

    def truncate(self, order: int) -> tuple[np.ndarray, np.ndarray]:
        """(T, T⁺): z = T x, x ≈ T⁺ z; the reduced model is (T A T⁺, T B, C T⁺, D)."""
        root = 1.0 / np.sqrt(self.hankel_singular_values[:order])
        project = (self._z[:, :order] * root).T @ self._lq.T
        expand = self._lp @ self._yt[:order].T * root
        return project, expand


def _psd_factor(m: np.ndarray) -> np.ndarray:
    """A factor L with L Lᵀ = m for a symmetric positive semidefinite m (eigh; negative
    round-off eigenvalues are set to zero)."""
    w, v = np.linalg.eigh(0.5 * (m + m.T))
    return v * np.sqrt(np.clip(w, 0.0, None))


def balance(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> Balancing | None:
    """The balancing of the stable (A, B, C) with every input and output weighted to unit
    size, or None when A is not stable (its Gramians do not exist).

    The weights make the truncation error relative, channel by channel: each output row is
    scaled by its RMS response to unit white inputs (controllability Gramian P₀), then each
    input column by its output energy bᵀ Q b (Q the observability Gramian of the scaled
    outputs), and the balancing uses the Gramians of the scaled model.

    Parameters
    ----------
    A, B, C : arrays
        Continuous-time model (n, n), (n, m), (p, n); only the inputs and outputs that
        matter should be passed.
    """
    if np.max(np.linalg.eigvals(A).real) >= 0.0:
        return None
    lyap = scipy.linalg.solve_continuous_lyapunov
    P0 = lyap(A, -B @ B.T)
    rms = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", C, P0, C), 0.0, None))
    c = C[rms > 0.0] / rms[rms > 0.0, None]
    Q = lyap(A.T, -c.T @ c)
    energy = np.sqrt(np.clip(np.einsum("ji,jk,ki->i", B, Q, B), 0.0, None))
    b = B[:, energy > 0.0] / energy[energy > 0.0]
    P = lyap(A, -b @ b.T)
    lp, lq = _psd_factor(P), _psd_factor(Q)
    z, s, yt = np.linalg.svd(lq.T @ lp)
    return Balancing(s, z, yt, lp, lq)
