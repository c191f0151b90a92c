"""Frequency-domain flutter of the modal model: the p-k method and the k (V-g) method.

The modal model with unsteady strip theory (:func:`avc_mj.modal.aero.unsteady_modal_aero`)
for harmonic motion at frequency ω, with C(k) at each quadrature station's reduced
frequency k_s = ω b_s / V::

    [p² (M + M_A) + p (D − D_nc − F_Dc(C)) + K − F_Kc(C)] q = 0

**p-k** (:func:`pk_roots`): per structural mode, iterate ``ω ← Im p`` with C at the real
k = ω b / V until p stops changing; ``Re p`` is the (approximate) damping, exact where it is
zero (the flutter point). ``c_function="theodorsen"`` uses the exact C(k) (Hankel
functions); ``"jones"`` the rational approximation of the time-domain model's lag states.
With ``continuation=True`` the rational C is evaluated at the complex reduced frequency
``k = −i p b / V`` instead, and the converged p are then the eigenvalues of the time-domain
augmented state space exactly (the same model solved by a second method).

**k method** (:func:`k_method`): at each reduced frequency k, harmonic motion with an
artificial structural damping g: ``K (1 + i g) q = ω² [M + M_A + A(k)] q``; ``V = ω b / k``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.optimize

from avc_mj.config.aero import AeroParams
from avc_mj.config.wing import WingConfig
from avc_mj.core.errors import ArgumentError, AvcMjError
from avc_mj.modal.aero import drag_torsion_stiffness, unsteady_modal_aero
from avc_mj.modal.model import ModalModel
from avc_mj.physics.theodorsen import JONES_WAGNER, rational_theodorsen, theodorsen

C_FUNCTIONS = ("theodorsen", "jones")
#: Relative change of p at which the p-k iteration stops (numerical tolerance).
PK_TOLERANCE = 1e-12
PK_MAX_ITERATIONS = 200


def _c_of(c_function: str, k: np.ndarray) -> np.ndarray:
    if c_function == "theodorsen":
        return theodorsen(np.abs(k.real))
    return rational_theodorsen(k, JONES_WAGNER)


class PkSystem:
    """p-k roots of the modal model against speed (the stability sweep's interface).

    Parameters
    ----------
    wing : WingConfig
    params : AeroParams
        Flight condition (the speed is replaced per call).
    bending_modes, torsion_modes : int
        Assumed modes.
    c_function : {"theodorsen", "jones"}
    continuation : bool
        Evaluate the (rational) C at the complex reduced frequency (see the module doc).
    """

    name = "pk"

    def __init__(
        self,
        wing: WingConfig,
        params: AeroParams,
        bending_modes: int,
        torsion_modes: int,
        c_function: str = "theodorsen",
        continuation: bool = False,
    ) -> None:
        if c_function not in C_FUNCTIONS:
            raise ArgumentError("c_function", c_function, f"one of {C_FUNCTIONS}")
        if continuation and c_function != "jones":
            raise ArgumentError(
                "continuation", continuation, "False for the exact Theodorsen function"
            )
        self.wing = wing
        self.params = params
        self.c_function = c_function
        self.continuation = continuation
        self.model = ModalModel(wing, bending_modes, torsion_modes)
        self._memo: dict = {}
        m, k = self.model.M, self.model.K
        w2 = np.linalg.eigvals(np.linalg.solve(m, k))
        self._omega0 = np.sort(np.sqrt(np.abs(w2.real)))
        self.reference_semichord_m = float(
            np.sum(
                self.model.quad.weight_m * self.model.section_arrays(self.model.quad.s_m)["chord_m"]
            )
            / (2.0 * self.model.span_m)
        )

    def _matrix(self, speed_m_s: float, p: complex) -> np.ndarray:
        """Companion matrix of the quadratic problem with C at the root guess p."""
        aero = self._aero(speed_m_s)
        circ = aero.circulatory
        if self.continuation:
            k = -1j * p / circ.rate_per_s
        else:
            k = np.full(circ.rate_per_s.shape, abs(p.imag)) / circ.rate_per_s
        c = _c_of(self.c_function, np.asarray(k))
        k_c, d_c = circ.matrices(c)
        mm = self.model
        m_tot = mm.M + aero.m_added
        n = mm.n
        a = np.zeros((2 * n, 2 * n), dtype=complex)
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.linalg.solve(m_tot, mm.K + self._drag_stiffness(speed_m_s) - k_c)
        a[n:, n:] = -np.linalg.solve(m_tot, mm.D - aero.d_nc - d_c)
        return a

    def _drag_stiffness(self, speed_m_s: float) -> np.ndarray:
        key = ("drag", speed_m_s)
        if key not in self._memo:
            params = replace(self.params, speed_m_s=speed_m_s)
            self._memo[key] = drag_torsion_stiffness(self.model, params)
        return self._memo[key]

    def _aero(self, speed_m_s: float):
        key = ("aero", speed_m_s)
        if key not in self._memo:
            self._memo[key] = unsteady_modal_aero(
                self.model, replace(self.params, speed_m_s=speed_m_s)
            )
        return self._memo[key]

    def roots(self, speed_m_s: float, guesses: np.ndarray | None = None) -> np.ndarray:
        """Converged p (1/s), one per structural mode (Im p >= 0), in mode order."""
        v = float(speed_m_s)
        if not v > 0.0:
            raise ArgumentError("speed_m_s", speed_m_s, "> 0 (the p-k method divides by V)")
        if guesses is None:
            lower = [s for s in self._memo if isinstance(s, float) and s < v]
            guesses = self._memo[max(lower)] if lower else 1j * self._omega0
        out = np.empty(guesses.size, dtype=complex)
        for j, p in enumerate(guesses):
            for _ in range(PK_MAX_ITERATIONS):
                lam = np.linalg.eigvals(self._matrix(v, p))
                if not self.continuation:
                    lam = lam[lam.imag >= 0.0]
                new = lam[np.argmin(np.abs(lam - p))]
                done = abs(new - p) <= PK_TOLERANCE * max(abs(new), 1.0)
                p = new
                if done:
                    break
            else:
                raise AvcMjError(
                    f"p-k iteration did not converge at {v:g} m/s (mode {j + 1}, p = {p:.6g})"
                )
            out[j] = p
        self._memo[v] = out
        return out

    # the interface of stability._System
    def eigenvalues(self, speed_m_s: float) -> np.ndarray:
        v = float(speed_m_s)
        return self._memo[v] if v in self._memo else self.roots(v)

    def flutter_indicator(self, speed_m_s: float) -> float:
        lam = self.eigenvalues(speed_m_s)
        osc = lam[np.abs(lam.imag) > 1e-9 * np.maximum(np.abs(lam), 1.0)]
        return float(osc.real.max()) if osc.size else -1.0


@dataclass(frozen=True)
class PkFlutter:
    """A p-k flutter point."""

    speed_m_s: float
    omega_rad_s: float
    reduced_frequency: float
    root: complex


def pk_flutter(
    system: PkSystem, speeds_m_s: np.ndarray, resolution_m_s: float = 1e-4
) -> PkFlutter | None:
    """First speed where a p-k root's real part crosses zero (bracketed by the sweep,
    refined by :func:`scipy.optimize.brentq` to ``resolution_m_s``); None if none."""
    v = np.asarray(speeds_m_s, dtype=float)
    ind = [system.flutter_indicator(s) for s in v]
    up = [i for i in range(1, v.size) if ind[i] > 0.0 >= ind[i - 1]]
    if not up:
        return None
    i = up[0]
    speed = float(
        scipy.optimize.brentq(system.flutter_indicator, v[i - 1], v[i], xtol=resolution_m_s)
    )
    lam = system.eigenvalues(speed)
    root = complex(lam[np.argmax(lam.real)])
    omega = abs(root.imag)
    return PkFlutter(speed, omega, omega * system.reference_semichord_m / speed, root)


@dataclass(frozen=True)
class KMethodResult:
    """k-method (V-g) branches: per reduced frequency, per mode, speed and damping g."""

    reduced_frequency: np.ndarray  # (n_k,)
    speed_m_s: np.ndarray  # (n_k, n)
    omega_rad_s: np.ndarray  # (n_k, n)
    g: np.ndarray  # (n_k, n)


def k_method(system: PkSystem, reduced_frequencies: np.ndarray) -> KMethodResult:
    """The k (V-g) method on the modal model (structural viscous damping D is left out:
    the k method represents damping by g only; the Goland wing has none).

    All aerodynamic matrices are ∝ ρ V² at fixed k; with V = ω b / k they are ω² times a
    matrix A(k), and ``K (1 + i g) = ω² (M + M_A + A(k))`` is a linear eigenproblem.
    """
    kk = np.asarray(reduced_frequencies, dtype=float)
    if kk.ndim != 1 or np.any(kk <= 0.0):
        raise ArgumentError("reduced_frequencies", reduced_frequencies, "values > 0")
    b = system.reference_semichord_m
    v_ref = 1.0
    aero = unsteady_modal_aero(system.model, replace(system.params, speed_m_s=v_ref))
    k_drag = drag_torsion_stiffness(system.model, replace(system.params, speed_m_s=v_ref))
    circ = aero.circulatory
    mm = system.model
    n = mm.n
    out_v = np.empty((kk.size, n))
    out_w = np.empty((kk.size, n))
    out_g = np.empty((kk.size, n))
    for i, k in enumerate(kk):
        omega_ref = k * v_ref / b  # ω at V = v_ref
        c = _c_of(system.c_function, np.full(circ.rate_per_s.shape, omega_ref) / circ.rate_per_s)
        k_c, d_c = circ.matrices(c)
        # aero force per unit q at (V = v_ref, ω_ref): k_c + i ω_ref (d_c + d_nc) + ω² m_added
        f_ref = k_c + 1j * omega_ref * (d_c + aero.d_nc)
        a_k = f_ref / omega_ref**2  # K q = ω² (M + M_A) q + f q, f ∝ ω² at fixed k
        a_k = a_k - k_drag / omega_ref**2  # the drag's geometric stiffness, ∝ V² too
        lam = np.linalg.eigvals(np.linalg.solve(mm.K, mm.M + aero.m_added + a_k))
        omega = 1.0 / np.sqrt(lam.real)
        order = np.argsort(omega)
        out_w[i] = omega[order]
        out_g[i] = (lam.imag / lam.real)[order]
        out_v[i] = out_w[i] * b / k
    return KMethodResult(kk, out_v, out_w, out_g)


def k_method_flutter(
    system: PkSystem, reduced_frequencies: np.ndarray, tol: float = 1e-12
) -> PkFlutter | None:
    """Lowest speed where a k-method branch's g crosses zero (from g < 0 at the higher k,
    i.e. the lower speed, to g > 0), refined by :func:`scipy.optimize.brentq` in k."""
    res = k_method(system, np.sort(np.asarray(reduced_frequencies, dtype=float)))
    best: PkFlutter | None = None
    for j in range(res.g.shape[1]):
        g = res.g[:, j]
        for i in range(g.size - 1):
            if g[i] > 0.0 >= g[i + 1]:  # k ascending: speed descending

                def g_of(k: float, j: int = j) -> float:
                    return float(k_method(system, np.array([k])).g[0, j])

                k = float(
                    scipy.optimize.brentq(
                        g_of, res.reduced_frequency[i], res.reduced_frequency[i + 1], xtol=tol
                    )
                )
                one = k_method(system, np.array([k]))
                cand = PkFlutter(
                    float(one.speed_m_s[0, j]),
                    float(one.omega_rad_s[0, j]),
                    k,
                    complex(0.0, one.omega_rad_s[0, j]),
                )
                if best is None or cand.speed_m_s < best.speed_m_s:
                    best = cand
    return best
