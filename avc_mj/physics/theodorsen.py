"""Classical unsteady thin-aerofoil functions: Theodorsen, Wagner (R.T. Jones), Küssner, Sears.

Reduced frequency ``k = omega b / V`` (b the semichord) and reduced time ``s = V t / b``
(semichords travelled). The exponential approximations below are the rational
approximations used by the unsteady strip model (:mod:`avc_mj.physics.unsteady`); the exact
functions (Hankel and Bessel functions of :mod:`scipy.special`) are the references they are
checked against.
"""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.special
from numpy.typing import ArrayLike, NDArray

from avc_mj.core.errors import ArgumentError

FloatArray = NDArray[np.float64]

#: R.T. Jones's two-term approximation of Wagner's function, phi(s) = 1 - sum A e^{-beta s}:
#: pairs (A_i, beta_i). R.T. Jones, "The unsteady lift of a wing of finite aspect ratio",
#: NACA Report 681 (1940); Bisplinghoff, Ashley & Halfman, "Aeroelasticity" (1955), Eq. 5-172.
JONES_WAGNER: tuple[tuple[float, float], ...] = ((0.165, 0.0455), (0.335, 0.3))

#: Two-term approximation of Küssner's sharp-edged-gust function,
#: psi(s) = 1 - sum B e^{-gamma s}: pairs (B_j, gamma_j). Sears & Sparks (1941), J. Aero.
#: Sci. 8(3); Bisplinghoff, Ashley & Halfman (1955), Eq. 5-384 (s from the leading edge's
#: entry into the gust).
KUSSNER: tuple[tuple[float, float], ...] = ((0.5, 0.13), (0.5, 1.0))

#: Five-term minimax approximation of Küssner's function, pairs (B_j, gamma_j) with
#: sum B = 1: the amplitudes minimising the largest error against :func:`kussner_exact`
#: (linear programme) for rates found by Nelder-Mead on log gamma with gamma <= 200, on
#: s in [1e-4, 2000] semichords; tools/fit_kussner.py reproduces it (fit 0.00522, then
#: rounded to 4 decimals with the largest B closing sum B = 1). Largest error of these
#: rounded constants 0.00526 (on 998 points from s = 1e-4 to 2000; the two-term
#: :data:`KUSSNER` is up to 0.094 off). The exact psi rises like ~0.45 sqrt(s) at the
#: leading edge's entry, so the fit needs one fast "penetration" term (gamma = 200):
#: MuJoCo integrates such terms exactly for a gust held over the step
#: (:data:`avc_mj.mj.unsteady_callback.EXACT_GUST_RATE`).
KUSSNER_MINIMAX5: tuple[tuple[float, float], ...] = (
    (0.0375, 0.0130),
    (0.3057, 0.1002),
    (0.4529, 0.5057),
    (0.1585, 5.3929),
    (0.0454, 200.0),
)

#: The Küssner approximations ``[aero] kussner`` names (:data:`avc_mj.config.aero.KUSSNER_CHOICES`).
KUSSNER_APPROXIMATIONS: dict[str, tuple[tuple[float, float], ...]] = {
    "sears_sparks": KUSSNER,
    "minimax5": KUSSNER_MINIMAX5,
}


def _k_array(k: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(k, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
        raise ArgumentError("k", k, "finite reduced frequencies >= 0")
    return arr


def theodorsen(k: ArrayLike) -> NDArray[np.complex128]:
    """Theodorsen's function C(k) = H1(k) / (H1(k) + i H0(k)), H_n the Hankel functions of
    the second kind (exact; C(0) = 1).

    Parameters
    ----------
    k : array_like
        Reduced frequency omega b / V, >= 0.
    """
    kk = _k_array(k)
    out = np.ones(kk.shape, dtype=complex)
    pos = kk > 0.0
    h1 = scipy.special.hankel2(1, kk[pos])
    h0 = scipy.special.hankel2(0, kk[pos])
    out[pos] = h1 / (h1 + 1j * h0)
    return out[()] if out.ndim == 0 else out


def rational_theodorsen(
    k: ArrayLike, terms: tuple[tuple[float, float], ...] = JONES_WAGNER
) -> NDArray[np.complex128]:
    """The rational C(k) ≈ 1 − Σ A_i ik / (ik + β_i) of an exponential Wagner approximation.

    For complex ``k`` (p-k with damping, ``k = -i p``) this is the analytic continuation.
    """
    kk = np.asarray(k, dtype=complex)
    out = np.ones(kk.shape, dtype=complex)
    for amp, rate in terms:
        out = out - amp * 1j * kk / (1j * kk + rate)
    return out[()] if out.ndim == 0 else out


def wagner_approx(s: ArrayLike, terms: tuple[tuple[float, float], ...] = JONES_WAGNER):
    """Wagner's indicial lift function phi(s) ≈ 1 − Σ A e^{−β s} (s >= 0)."""
    ss = np.asarray(s, dtype=float)
    return 1.0 - sum(a * np.exp(-b * ss) for a, b in terms)


def kussner_approx(s: ArrayLike, terms: tuple[tuple[float, float], ...] = KUSSNER):
    """Küssner's sharp-edged-gust function psi(s) ≈ 1 − Σ B e^{−γ s} (s >= 0)."""
    ss = np.asarray(s, dtype=float)
    return 1.0 - sum(a * np.exp(-b * ss) for a, b in terms)


def sears(k: ArrayLike) -> NDArray[np.complex128]:
    """Sears's function S(k) = [J0(k) − i J1(k)] C(k) + i J1(k) (gust referred to mid-chord)."""
    kk = _k_array(k)
    j0, j1 = scipy.special.j0(kk), scipy.special.j1(kk)
    return (j0 - 1j * j1) * theodorsen(kk) + 1j * j1


def kussner_exact(s: ArrayLike) -> FloatArray:
    """Küssner's function psi(s) from the exact Sears function, s from the leading edge's
    entry into a sharp-edged gust (s in semichords).

    The lift per unit gust relative to the leading edge has the transfer function
    H(k) = S(k) e^{−ik}; its step response is the causal sine transform
    psi(s) = (2/pi) ∫_0^∞ Re H(k) sin(k s) / k dk, evaluated as
    1 + (2/pi) ∫_0^∞ (Re H(k) − 1) sin(k s) / k dk (∫ sin(ks)/k dk = pi/2; the integrand is
    then bounded at k = 0) by QUADPACK's Fourier rule QAWF (scipy.integrate.quad).
    """
    ss = np.atleast_1d(np.asarray(s, dtype=float))

    def integrand(k: float) -> float:
        k = max(k, 1e-12)
        return (float(np.real(sears(k) * np.exp(-1j * k))) - 1.0) / k

    out = np.zeros(ss.shape)
    for i, si in enumerate(ss):
        if si > 0.0:
            val, _ = scipy.integrate.quad(integrand, 0.0, np.inf, weight="sin", wvar=si, limlst=200)
            out[i] = 1.0 + 2.0 / np.pi * val
    return out
