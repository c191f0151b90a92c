"""Sliding-mode slewing control (slewing-beam note, Eq. 8) and the smooth reference path.

The slewing loop is designed as if the arm were rigid (the note's decentralised split):
θ̈ = −c_m θ̇ + b_m v_m + d_m, with b_m = r K_T α_m / (J + r²J_m), c_m = C_v / (J + r²J_m)
and d_m everything else (dry friction, amplifier bias, the arm's reaction). With the
tracking error e = θ − θ̄ and the sliding surface s = ė + λ_s e, the law

    v_m = (1/b_m) [ θ̄̈ − λ_s ė + c_m θ̇ − d̂_m − g_m sat(s/φ) ]

gives ṡ = (d_m − d̂_m) − g_m sat(s/φ), so s reaches 0 whenever g_m > |d_m − d̂_m|
(the sliding condition). φ = 0 is the sign function of Eq. 8 (chattering at the sampling
rate); φ > 0 is the boundary layer. The disturbance estimate is the nominal Coulomb
friction along the reference rate and the amplifier bias:
d̂_m = b_bias − a_c sgn(θ̄̇) (the note's Eq. 8 prints θ̈ + c_m θ̇ without bars: OCR lost them;
the surface term −λ_s ė is the usual equivalent-control part).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from .base import ControllerDesignError, SampledController, get_signal


class SlewPath:
    """Minimum-jerk (quintic) path from θ₀ to θ₁ over [t₀, t₀ + T], held after.

    θ̄(τ) = θ₀ + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = (t − t₀)/T: zero rate and acceleration at both
    ends; peak rate 1.875 Δ/T, peak acceleration 5.7735 Δ/T².
    """

    def __init__(
        self, theta0_rad: float, theta1_rad: float, start_s: float, duration_s: float
    ) -> None:
        values = (theta0_rad, theta1_rad, start_s, duration_s)
        if not all(math.isfinite(v) for v in values) or duration_s <= 0.0:
            raise ControllerDesignError("path", values, "finite angles/times, duration > 0 s")
        self.theta0_rad, self.theta1_rad = float(theta0_rad), float(theta1_rad)
        self.start_s, self.duration_s = float(start_s), float(duration_s)

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    def __call__(self, t_s: float) -> tuple[float, float, float]:
        """(θ̄, θ̄̇, θ̄̈) at ``t_s``."""
        T, d = self.duration_s, self.theta1_rad - self.theta0_rad
        tau = min(max((t_s - self.start_s) / T, 0.0), 1.0)
        p = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        dp = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
        ddp = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
        return self.theta0_rad + d * p, d * dp, d * ddp

    def angle(self, t_s: float) -> float:
        """θ̄(t)."""
        return self(t_s)[0]


class SlidingModeSlew(SampledController):
    """Eq. 8 on the hub angle; one output: the servo-amplifier voltage v_m (V).

    Parameters
    ----------
    path : SlewPath
        Reference θ̄(t).
    b_m : float
        Hub acceleration per volt, rad/s²/V (> 0).
    c_m : float
        Viscous rate, 1/s (>= 0).
    surface_slope_1_s : float
        λ_s (> 0).
    switching_gain_rad_s2 : float
        g_m (>= 0).
    boundary_layer_rad_s : float
        φ (0: the sign function).
    coulomb_accel_rad_s2 : float
        a_c = C_c / (J + r²J_m) of the estimate (>= 0).
    bias_accel_rad_s2 : float
        Known amplifier-bias acceleration r K_T β_m / (J + r²J_m).
    period_s : float
        Sampling period, s.
    v_max_v : float
        Amplifier input limit, V.
    """

    def __init__(
        self,
        path: SlewPath,
        *,
        b_m: float,
        c_m: float,
        surface_slope_1_s: float,
        switching_gain_rad_s2: float,
        boundary_layer_rad_s: float = 0.0,
        coulomb_accel_rad_s2: float = 0.0,
        bias_accel_rad_s2: float = 0.0,
        period_s: float,
        v_max_v: float,
    ) -> None:
        checks = {
            "b_m": (b_m, b_m > 0.0),
            "c_m": (c_m, c_m >= 0.0),
            "surface_slope_1_s": (surface_slope_1_s, surface_slope_1_s > 0.0),
            "switching_gain_rad_s2": (switching_gain_rad_s2, switching_gain_rad_s2 >= 0.0),
            "boundary_layer_rad_s": (boundary_layer_rad_s, boundary_layer_rad_s >= 0.0),
            "coulomb_accel_rad_s2": (coulomb_accel_rad_s2, coulomb_accel_rad_s2 >= 0.0),
            "bias_accel_rad_s2": (bias_accel_rad_s2, True),
        }
        for name, (value, ok) in checks.items():
            if not (math.isfinite(value) and ok):
                raise ControllerDesignError(name, value, "a finite value in range (see docs)")
        self.path = path
        self.b_m, self.c_m = float(b_m), float(c_m)
        self.slope = float(surface_slope_1_s)
        self.gain = float(switching_gain_rad_s2)
        self.phi = float(boundary_layer_rad_s)
        self.a_c, self.a_bias = float(coulomb_accel_rad_s2), float(bias_accel_rad_s2)
        super().__init__(period_s, [v_max_v])

    def switching(self, s: float) -> float:
        """sgn(s) (φ = 0) or sat(s/φ)."""
        if self.phi == 0.0:
            return float(np.sign(s))
        return float(np.clip(s / self.phi, -1.0, 1.0))

    def _command(self, measurement: Mapping[str, NDArray[np.float64]]) -> np.ndarray:
        theta = float(get_signal(measurement, "theta", 1, finite=True)[0])
        rate = float(get_signal(measurement, "theta_dot", 1, finite=True)[0])
        ref, ref_rate, ref_acc = self.path(self._last_sample_s)
        e, e_dot = theta - ref, rate - ref_rate
        s = e_dot + self.slope * e
        d_hat = self.a_bias - self.a_c * float(np.sign(ref_rate))
        self.last_surface = s
        v = ref_acc - self.slope * e_dot + self.c_m * rate - d_hat - self.gain * self.switching(s)
        return np.array([v / self.b_m])

    def _reset_state(self) -> None:
        self.last_surface = 0.0
