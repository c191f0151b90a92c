"""Assumed mode shapes: clamped-free beam bending and clamped-free shaft torsion.

Bending (Euler-Bernoulli cantilever), with x = λ s / L::

    φ(x) = cosh x − cos x − σ (sinh x − sin x),   σ = (sinh λ − sin λ) / (cosh λ + cos λ)

where λ solves cos λ cosh λ = −1. The textbook form subtracts two numbers of size e^x and
loses every digit past mode ~10, so it is evaluated as
cosh x − σ sinh x = ½[(1 − σ) eˣ + (1 + σ) e⁻ˣ] with (1 − σ) eˣ written with e^{x−λ}
(see :func:`_growing_part`): every term is bounded by 2, at any mode number.

Torsion (uniform shaft, clamped-free): ψ_j(s) = sin((2j − 1) π s / (2L)).

Normalisation ("classical", the one thesis Appendix A.3 uses): ∫₀ᴸ φ² ds = L, tip
|φ(L)| = 2; ψ as written (∫ψ² ds = L/2, ψ(L) = ±1). Sign of the bending modes: see
:func:`bending_shape` ``sign``.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy.optimize import brentq


@cache
def cantilever_root(n: int) -> float:
    """The n-th root (n >= 1) of cos λ cosh λ = −1, to machine precision.

    Solved as cos λ + 1/cosh λ = 0, which is well scaled for every n; the n-th root lies in
    ((n − 1)π, nπ) (for n = 1 in (π/2, π)), where the function changes sign exactly once.
    """
    if n < 1:
        raise ValueError(f"mode number n = {n}: must be >= 1")

    def f(x: float) -> float:
        return np.cos(x) + 1.0 / np.cosh(x)

    lo = (n - 1) * np.pi if n > 1 else 0.5 * np.pi
    return float(brentq(f, lo, n * np.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))


def cantilever_roots(count: int) -> np.ndarray:
    """The first ``count`` roots of cos λ cosh λ = −1."""
    return np.array([cantilever_root(n) for n in range(1, count + 1)])


def _sigma(lam: float) -> float:
    """σ = (sinh λ − sin λ)/(cosh λ + cos λ), written with e^{−λ} so it never overflows."""
    em = np.exp(-lam)
    return (1.0 - 2.0 * em * np.sin(lam) - em * em) / (1.0 + 2.0 * em * np.cos(lam) + em * em)


def _growing_part(x: np.ndarray, lam: float) -> np.ndarray:
    """½ (1 − σ) eˣ, bounded for 0 <= x <= λ.

    1 − σ = (e^{−λ} + cos λ + sin λ)/(cosh λ + cos λ), and
    cosh λ + cos λ = ½ e^λ (1 + 2 cos λ e^{−λ} + e^{−2λ}).
    """
    em = np.exp(-lam)
    num = em + np.cos(lam) + np.sin(lam)
    den = 1.0 + 2.0 * np.cos(lam) * em + em * em
    return np.exp(x - lam) * num / den


def bending_shape(
    n: int, s_m: np.ndarray, span_m: float, derivative: int = 0, sign: str = "tip_positive"
) -> np.ndarray:
    """The n-th clamped-free bending shape or its derivative (0..3) at stations ``s_m``.

    Parameters
    ----------
    n : int
        Mode number, 1-based.
    s_m : array
        Span stations, 0 <= s <= span.
    span_m : float
        Beam length L.
    derivative : int
        0: φ, 1: dφ/ds, 2: d²φ/ds², 3: d³φ/ds³.
    sign : {"tip_positive", "root_curvature_positive"}
        "tip_positive" flips the even modes of the textbook form so that φ(L) = +2 for every
        mode (the sign convention that reproduces thesis Appendix A.3);
        "root_curvature_positive" keeps the textbook form (φ''(0) > 0 for every mode).
    """
    lam = cantilever_root(n)
    beta = lam / span_m
    x = beta * np.asarray(s_m, dtype=float)
    sig = _sigma(lam)
    a = _growing_part(x, lam)  # ½(1−σ)eˣ
    b = 0.5 * (1.0 + sig) * np.exp(-x)  # ½(1+σ)e⁻ˣ
    c, s = np.cos(x), np.sin(x)
    if derivative == 0:
        val = a + b - c + sig * s
    elif derivative == 1:
        val = beta * (a - b + s + sig * c)
    elif derivative == 2:
        val = beta**2 * (a + b + c - sig * s)
    elif derivative == 3:
        val = beta**3 * (a - b - s - sig * c)
    else:
        raise ValueError(f"derivative = {derivative}: must be 0, 1, 2 or 3")
    if sign == "tip_positive":
        val = val * (1.0 if n % 2 == 1 else -1.0)
    elif sign != "root_curvature_positive":
        raise ValueError(f"sign = {sign!r}: must be 'tip_positive' or 'root_curvature_positive'")
    return val


def torsion_shape(j: int, s_m: np.ndarray, span_m: float, derivative: int = 0) -> np.ndarray:
    """The j-th clamped-free shaft torsion shape sin((2j−1)πs/2L) or its first derivative."""
    k = (2 * j - 1) * np.pi / (2.0 * span_m)
    s = np.asarray(s_m, dtype=float)
    if derivative == 0:
        return np.sin(k * s)
    if derivative == 1:
        return k * np.cos(k * s)
    raise ValueError(f"derivative = {derivative}: must be 0 or 1")


def uniform_bending_omega(n: int, ei_nm2: float, mass_kg_m: float, span_m: float) -> float:
    """Analytic n-th bending frequency of a uniform cantilever, rad/s: λ² √(EI / (m L⁴))."""
    return cantilever_root(n) ** 2 * np.sqrt(ei_nm2 / (mass_kg_m * span_m**4))


def uniform_torsion_omega(j: int, gj_nm2: float, inertia_kg_m: float, span_m: float) -> float:
    """Analytic j-th torsion frequency of a uniform clamped-free shaft, rad/s."""
    return (2 * j - 1) * np.pi / (2.0 * span_m) * np.sqrt(gj_nm2 / inertia_kg_m)
