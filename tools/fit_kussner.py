"""Minimax exponential fit of Küssner's sharp-edged-gust function (the ``KUSSNER_MINIMAX5``
constant of :mod:`avc_mj.physics.theodorsen`).

psi(s) ≈ 1 − Σ B_j e^{−γ_j s} with Σ B_j = 1 (psi(0) = 0), fitted to the exact function
(:func:`avc_mj.physics.theodorsen.kussner_exact`, the Sears-function sine transform) on
s in geomspace(1e-4, 1, 120) ∪ linspace(1, 20, 150) ∪ geomspace(20, 2000, 120): for fixed
rates γ the amplitudes B that minimise the largest error are a linear programme
(``scipy.optimize.linprog``, HiGHS); the rates are searched by Nelder-Mead on log γ with
γ capped at :data:`MAX_RATE` (deterministic start, no randomness). Prints the terms, the
largest error of the fit and of the rounded constants on a finer check grid.

Run: ``python tools/fit_kussner.py`` (about a minute: the exact function costs ~20 ms a point).
"""

from __future__ import annotations

import numpy as np
import scipy.optimize

from avc_mj.physics.theodorsen import KUSSNER_MINIMAX5, kussner_exact

#: Fastest rate allowed (semichords⁻¹): the penetration term of the fit sits at this bound.
MAX_RATE = 200.0
#: Starting rates of the search (log-spaced over the decades psi spans).
START_RATES = (0.01, 0.1, 0.5, 5.0, 100.0)


def reduced_time_grid(counts: tuple[int, int, int]) -> np.ndarray:
    """Reduced times (semichords) from 1e-4 to 2000: ``counts`` points log-spaced on
    [1e-4, 1], uniform on [1, 20] and log-spaced on [20, 2000]."""
    n_lo, n_mid, n_hi = counts
    return np.unique(
        np.concatenate(
            [
                np.geomspace(1e-4, 1.0, n_lo),
                np.linspace(1.0, 20.0, n_mid),
                np.geomspace(20.0, 2e3, n_hi),
            ]
        )
    )


def fit_grid() -> np.ndarray:
    """The fit's reduced times (semichords)."""
    return reduced_time_grid((120, 150, 120))


def check_grid() -> np.ndarray:
    """A finer grid for the rounded constants (about three times the fit's density)."""
    return reduced_time_grid((300, 400, 300))


def best_amplitudes(rates: np.ndarray, s: np.ndarray, psi: np.ndarray) -> tuple[np.ndarray, float]:
    """Amplitudes B (Σ B = 1) minimising max |1 − Σ B e^{−γ s} − psi| for fixed rates: LP in
    (B, t), minimise t subject to ±(1 − E B − psi) <= t."""
    e = np.exp(-np.outer(s, rates))
    n, m = rates.size, s.size
    ones = np.ones((m, 1))
    # 1 − E B − psi <= t  →  −E B − t <= psi − 1;   E B + psi − 1 <= t  →  E B − t <= 1 − psi
    a_ub = np.vstack([np.hstack([-e, -ones]), np.hstack([e, -ones])])
    b_ub = np.concatenate([psi - 1.0, 1.0 - psi])
    a_eq = np.hstack([np.ones((1, n)), np.zeros((1, 1))])
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = scipy.optimize.linprog(
        cost,
        A_ub=a_ub,
        b_ub=b_ub,
        A_eq=a_eq,
        b_eq=[1.0],
        bounds=[(None, None)] * n + [(0.0, None)],
        method="highs",
    )
    if not res.success:
        return np.full(n, np.nan), np.inf
    return res.x[:n], float(res.x[-1])


def fit(
    s: np.ndarray, psi: np.ndarray, start: tuple[float, ...] = START_RATES
) -> tuple[np.ndarray, np.ndarray, float]:
    """Rates, amplitudes (sorted by rate) and the largest error on ``s``."""

    def rates_of(u: np.ndarray) -> np.ndarray:
        return np.minimum(np.exp(u), MAX_RATE)

    def objective(u: np.ndarray) -> float:
        return best_amplitudes(rates_of(u), s, psi)[1]

    u = np.log(np.asarray(start, dtype=float))
    for _ in range(3):  # restarts from the last optimum (Nelder-Mead stalls on the cap)
        res = scipy.optimize.minimize(
            objective,
            u,
            method="Nelder-Mead",
            options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 4000, "maxfev": 8000},
        )
        u = res.x
    rates = rates_of(u)
    amps, err = best_amplitudes(rates, s, psi)
    order = np.argsort(rates)
    return rates[order], amps[order], err


def rounded(
    amps: np.ndarray, rates: np.ndarray, digits: int = 4
) -> tuple[tuple[float, float], ...]:
    """(B, γ) pairs rounded to ``digits`` decimals, the largest B closing Σ B = 1 exactly
    (so that psi(0) = 0 stays exact after rounding)."""
    b = np.round(amps, digits)
    big = int(np.argmax(b))
    b[big] = np.round(1.0 - (b.sum() - b[big]), digits)
    return tuple((float(bi), float(gi)) for bi, gi in zip(b, np.round(rates, digits), strict=True))


def max_error(terms: tuple[tuple[float, float], ...], s: np.ndarray, psi: np.ndarray) -> float:
    """Largest |1 − Σ B e^{−γ s} − psi| of (B, γ) pairs on ``s``."""
    b = np.array([t[0] for t in terms])
    g = np.array([t[1] for t in terms])
    return float(np.abs(1.0 - np.exp(-np.outer(s, g)) @ b - psi).max())


def main() -> None:
    s = fit_grid()
    psi = kussner_exact(s)
    rates, amps, err = fit(s, psi)
    print(f"minimax fit, {rates.size} terms, rates <= {MAX_RATE:g}: max error {err:.5f}")
    for b, g in zip(amps, rates, strict=True):
        print(f"  B = {b:.4f}  gamma = {g:.4f}")
    print(f"  sum B = {amps.sum():.12f}")
    fine = check_grid()
    psi_fine = kussner_exact(fine)
    terms = rounded(amps, rates)
    print(f"rounded (4 decimals, sum B = 1): {terms}")
    print(
        f"  max error {max_error(terms, s, psi):.5f} on the fit grid, "
        f"{max_error(terms, fine, psi_fine):.5f} on {fine.size} points"
    )
    print(
        f"KUSSNER_MINIMAX5 (rounded, in avc_mj.physics.theodorsen): max error "
        f"{max_error(KUSSNER_MINIMAX5, s, psi):.5f} on the fit grid, "
        f"{max_error(KUSSNER_MINIMAX5, fine, psi_fine):.5f} on {fine.size} points "
        f"from s = {fine[0]:g} to {fine[-1]:g}"
    )


if __name__ == "__main__":
    main()
