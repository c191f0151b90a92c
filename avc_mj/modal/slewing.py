"""The modal slewing-beam model (note Eq. 1–5): coupled rigid–flexible equations.

The elastic displacement relative to the rigid line through the clamp, v(x, t) = Φ(x) q(t)
(Eq. 1), uses Legendre admissible functions φ_k with φ_k″(x) = P_k(2x/L − 1) and
φ_k(0) = φ_k′(0) = 0 (clamped; K is then diagonal, a well-conditioned basis whose Galerkin
eigenvalues converge exponentially on the analytic tip-mass beam). With x measured from the
clamp and R the hub radius::

    M  = ∫ m ΦᵀΦ dx + M_t Φ(L)ᵀΦ(L) + J_t Φ′(L)ᵀΦ′(L)        (total mass matrix)
    K  = ∫ EI Φ″ᵀΦ″ dx                                        (total stiffness matrix)
    Φ̃  = ∫ m (R + x) Φ dx + M_t (R + L) Φ(L) + J_t Φ′(L)       (Eq. 2)
    J  = J_hub + ∫ m (R + x)² dx + M_t (R + L)² + J_t            (hub + arm, Eq. 4)

The clamped (premaneuver) eigenproblem K U = M U Λ, Uᵀ M U = I gives the modal coordinates
q = U η, of which ``model.modes`` are kept. Eq. 4 with the motor of Eq. 6 eliminated
(T_h from Eq. 6 into Eq. 4)::

    (J + r²J_m) θ̈ + Φ̃U η̈ + C_v θ̇ + F_dry = r K_T (α_m v_m + β_m)
    UᵀΦ̃ᵀ θ̈ + η̈ + D η̇ + (Λ − θ̇² I) η = Uᵀ B_a G_a v_a

with D = (2ζ/ω₁) Λ (the stiffness-proportional damping law the MuJoCo joints use),
B_a the per-plate-volt generalized forces of the actuators (the note's minus sign is
absorbed in the sign of B_a), and the sensors (Eq. 5) v_s = G_s C_s⁻¹ B_sᵀ U η.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import control
import numpy as np
import scipy.linalg
from numpy.polynomial import Legendre

from avc_mj.config.slewing import SlewingConfig
from avc_mj.core.errors import ArgumentError
from avc_mj.physics.slewing import (
    HUB_CONDITIONS,
    actuator_moment_per_command_nm_v,
    sensor_volts_per_slope,
)


@dataclass(frozen=True)
class SlewMode:
    """One natural mode of the slewing beam (hub clamped or hub free)."""

    index: int
    kind: str
    omega_rad_s: float
    damping_ratio: float

    @property
    def freq_hz(self) -> float:
        return self.omega_rad_s / (2.0 * np.pi)


class SlewingModalModel:
    """Assumed-modes model of one slewing-beam file.

    Parameters
    ----------
    cfg : SlewingConfig
        The validated file.
    assumed_modes, modes : int, optional
        Override the file's numbers of admissible functions and of kept clamped modes.
    """

    def __init__(
        self, cfg: SlewingConfig, assumed_modes: int | None = None, modes: int | None = None
    ) -> None:
        self.cfg = cfg
        self.n = cfg.model.assumed_modes if assumed_modes is None else assumed_modes
        self.n_r = cfg.model.modes if modes is None else modes
        if not 0 <= self.n_r <= self.n:
            raise ArgumentError("modes", self.n_r, f"an integer in [0, {self.n}]")
        b = cfg.beam
        self.length_m = b.length_m
        dom = [0.0, b.length_m]
        self._shapes = [Legendre.basis(k, domain=dom).integ(2, lbnd=0.0) for k in range(self.n)]
        self._build()

    # -- shapes ----------------------------------------------------------------------------
    def shapes(self, x_m: np.ndarray, derivative: int = 0) -> np.ndarray:
        """(n, len(x)) values of the admissible functions φ_k^(derivative)."""
        x = np.atleast_1d(np.asarray(x_m, dtype=float))
        return np.array([p.deriv(derivative)(x) if derivative else p(x) for p in self._shapes])

    def _build(self) -> None:
        cfg, b = self.cfg, self.cfg.beam
        L, R, m = b.length_m, cfg.hub.radius_m, b.mass_per_length_kg_m
        xg, wg = np.polynomial.legendre.leggauss(self.n + 4)
        x, w = 0.5 * L * (xg + 1.0), 0.5 * L * wg
        phi, d2 = self.shapes(x), self.shapes(x, 2)
        tip, tip1 = self.shapes(L)[:, 0], self.shapes(L, 1)[:, 0]
        self.M = (phi * (m * w)) @ phi.T + b.tip_mass_kg * np.outer(tip, tip)
        self.M += b.tip_inertia_kg_m2 * np.outer(tip1, tip1)
        self.K = (d2 * (b.ei_nm2 * w)) @ d2.T
        self.phi_tilde = phi @ (m * w * (R + x)) + b.tip_mass_kg * (R + L) * tip
        self.phi_tilde = self.phi_tilde + b.tip_inertia_kg_m2 * tip1
        arm = m * ((R + L) ** 3 - R**3) / 3.0 + b.tip_mass_kg * (R + L) ** 2 + b.tip_inertia_kg_m2
        self.J_kg_m2 = cfg.hub.inertia_kg_m2 + arm
        self.J_total_kg_m2 = self.J_kg_m2 + cfg.motor.reflected_inertia_kg_m2
        lam, U = scipy.linalg.eigh(self.K, self.M)
        self.lambda_all, self.U_all = lam, U  # Uᵀ M U = I (eigh normalisation)
        self.U = U[:, : self.n_r]
        self.Lambda = lam[: self.n_r]
        self.omega1_rad_s = float(np.sqrt(lam[0]))
        # piezo: generalized force per command volt (B_a G_a) and sensor rows
        self.B_a_G_a = self._slope_differences(cfg.actuators.bounds_m()) * (
            actuator_moment_per_command_nm_v(cfg)
        )
        self.sensor_rows = self._slope_differences(cfg.sensors.bounds_m()).T * (
            sensor_volts_per_slope(cfg)
        )

    def _slope_differences(self, bounds_m: np.ndarray) -> np.ndarray:
        """(n, k): φ′(x₂) − φ′(x₁) of every admissible function over each [x₁, x₂]."""
        return self.shapes(bounds_m[:, 1], 1) - self.shapes(bounds_m[:, 0], 1)

    # -- modal quantities ----------------------------------------------------------------
    @property
    def coupling(self) -> np.ndarray:
        """Φ̃ U (n_r,): inertial coupling of the hub with the kept modes."""
        return self.phi_tilde @ self.U

    @property
    def modal_input(self) -> np.ndarray:
        """Uᵀ B_a G_a (n_r, n_a): modal force per actuator command volt."""
        return self.U.T @ self.B_a_G_a

    @property
    def modal_sensor(self) -> np.ndarray:
        """G_s C_s⁻¹ B_sᵀ U (n_s, n_r): Eq. 5."""
        return self.sensor_rows @ self.U

    @property
    def damping_coefficients(self) -> np.ndarray:
        """Diagonal of D = (2ζ/ω₁) Λ (1/s)."""
        return 2.0 * self.cfg.beam.damping_ratio / self.omega1_rad_s * self.Lambda

    @cached_property
    def tip_row(self) -> np.ndarray:
        """Φ(L) U: tip line-of-sight displacement per modal coordinate (m)."""
        return self.shapes(self.length_m)[:, 0] @ self.U

    def omegas_rad_s(self, hub: str) -> np.ndarray:
        """Flexible natural frequencies (rad/s) with all admissible functions (clamped/free)."""
        if hub not in HUB_CONDITIONS:
            raise ArgumentError("hub", hub, f"one of {HUB_CONDITIONS}")
        if hub == "clamped":
            return np.sqrt(self.lambda_all)
        # hub free: Eq. 4 linearised at rest with J + r²J_m, all modes, no friction
        b = self.phi_tilde @ self.U_all
        n = self.n
        m_big = np.block([[np.array([[self.J_total_kg_m2]]), b[None, :]], [b[:, None], np.eye(n)]])
        k_big = np.diag(np.concatenate([[0.0], self.lambda_all]))
        w2 = scipy.linalg.eigh(k_big, m_big, eigvals_only=True)
        return np.sqrt(np.clip(w2[1:], 0.0, None))  # the first is the rigid slew (0)

    def modes(self, hub: str = "clamped", count: int | None = None) -> list[SlewMode]:
        """The natural modes as :class:`SlewMode` (damping from D on the clamped modes)."""
        om = self.omegas_rad_s(hub)[: count or self.n]
        zeta = self.cfg.beam.damping_ratio * om / self.omega1_rad_s
        return [
            SlewMode(i, f"bending ({hub} hub)", float(om[i]), float(zeta[i]))
            for i in range(len(om))
        ]

    def flexible_state_space(self) -> control.StateSpace:
        """Linear clamped-hub plant of the kept modes (η, η̇), named as ``controllers`` expect.

        States ``q[i]``, ``qdot[i]`` (here the modal coordinates η_i), inputs ``V[k]``
        (actuator command volts) and the hub acceleration ``theta_ddot`` (its load
        −UᵀΦ̃ᵀ θ̈), outputs the sensors ``s[k]`` (V) and ``tip_los`` (m).
        """
        n, na = self.n_r, self.cfg.actuators.count
        if n == 0:
            raise ArgumentError("modes", 0, ">= 1 kept mode for a flexible plant")
        A = np.block(
            [
                [np.zeros((n, n)), np.eye(n)],
                [-np.diag(self.Lambda), -np.diag(self.damping_coefficients)],
            ]
        )
        B = np.zeros((2 * n, na + 1))
        B[n:, :na] = self.modal_input
        B[n:, na] = -self.coupling
        C = np.vstack([np.hstack([self.modal_sensor, np.zeros_like(self.modal_sensor)])])
        C = np.vstack([C, np.concatenate([self.tip_row, np.zeros(n)])])
        ns = self.cfg.sensors.count
        return control.ss(
            A,
            B,
            C,
            np.zeros((ns + 1, na + 1)),
            states=[f"q[{i}]" for i in range(n)] + [f"qdot[{i}]" for i in range(n)],
            inputs=[f"V[{k}]" for k in range(na)] + ["theta_ddot"],
            outputs=[f"s[{k}]" for k in range(ns)] + ["tip_los"],
        )
