"""Modal positive position feedback (slewing-beam note, Eq. 10).

For each targeted mode i a second-order filter is driven by the modal coordinate
``eta_i`` estimated from the collocated patch sensors:

    f_i'' + c_i f_i' + lambda_i f_i = g_i eta_i,   lambda_i = omega_f^2,  c_i = 2 zeta_f omega_f,

``eta = sensor_to_mode @ s`` (default ``pinv`` of the q-part of the sensor rows ``s[*]``),
and the patch command is ``V = G_map @ f``. By default ``G_map = pinv(B_v)[:, targets]``
with ``B_v`` the qdot rows of the plant's ``V[*]`` columns (``= M^-1 Eu``, so
``pinv(Eu)`` for unit modal masses): the targeted mode then receives a modal acceleration
``f_i`` and no other mode is forced (when ``Eu`` has full row rank), as in the note's
Eq. 9 term ``(U^T B_a G_a)^+ f``.

Stability checks at design time (``ControllerDesignError`` with the numbers):

1. classical single-mode static condition: for an isolated mode with unit modal mass the
   characteristic polynomial is ``(s^2 + 2 zeta w s + w^2)(s^2 + c s + lambda) - g b e``
   (``b``: modal acceleration per unit ``f``, ``e``: estimated ``eta`` per unit ``q``; both
   1 with the defaults), stable iff ``g b e < w^2 lambda`` where
   ``w^2 = -A[qdot_i, q_i]``;
2. the continuous closed loop of the full plant plus all filters has every eigenvalue in
   the open left half-plane;
3. the same loop sampled at ``period_s`` (plant and filters both ZOH, one-sample
   computational delay as in :meth:`PPF.__call__`) has spectral radius < 1.

The filters are discretised exactly with a zero-order hold (``control.c2d(..., "zoh")``):
the estimated ``eta`` is held constant over each period.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .base import (
    ControllerDesignError,
    SampledController,
    as_period,
    check_continuous_loop,
    check_sampled_loop,
    get_signal,
    parse_modal_plant,
    zoh,
)


def _per_target(value: ArrayLike, m: int, field_name: str, *, allow_zero: bool) -> NDArray:
    v = np.asarray(value, dtype=float)
    v = np.full(m, float(v)) if v.ndim == 0 else v
    ok = np.all(np.isfinite(v)) and (np.all(v >= 0.0) if allow_zero else np.all(v > 0.0))
    if v.shape != (m,) or not ok:
        sign = ">= 0" if allow_zero else "> 0"
        raise ControllerDesignError(
            field_name, np.asarray(value).tolist(), f"{m} finite values {sign} (or a scalar)"
        )
    return v


def filter_bank(
    omega_f_rad_s: NDArray, zeta_f: NDArray, gains: NDArray
) -> tuple[NDArray, NDArray, NDArray]:
    """Continuous ``(A_f, B_f, C_f)`` of the PPF filters, state ``[f_1, f_1', f_2, ...]``."""
    m = omega_f_rad_s.size
    a_f = np.zeros((2 * m, 2 * m))
    b_f = np.zeros((2 * m, m))
    c_f = np.zeros((m, 2 * m))
    for j in range(m):
        a_f[2 * j, 2 * j + 1] = 1.0
        a_f[2 * j + 1, 2 * j] = -(omega_f_rad_s[j] ** 2)
        a_f[2 * j + 1, 2 * j + 1] = -2.0 * zeta_f[j] * omega_f_rad_s[j]
        b_f[2 * j + 1, j] = gains[j]
        c_f[j, 2 * j] = 1.0
    return a_f, b_f, c_f


class PPF(SampledController):
    """Bank of PPF filters on estimated modal coordinates; build with :meth:`design`.

    Attributes
    ----------
    targets : list of int
        Targeted mode indices.
    omega_f_rad_s, zeta_f, gains : ndarray (m,)
        Filter frequencies (rad/s), damping ratios and gains ``g_i`` of Eq. 10 (units
        1/s^4 with the default maps: ``f`` is a modal acceleration, ``eta`` a modal
        coordinate).
    gain_limits : ndarray (m,)
        Classical single-mode bounds ``w^2 lambda / (b e)`` (``inf`` if ``b e <= 0``).
    g_map : ndarray (np, m)
        Filter outputs to patch voltages.
    sensor_to_mode : ndarray (n, n_sensors)
        Sensor signals to estimated modal coordinates.
    A_fd, B_fd, C_f : ndarray
        ZOH-discretised filter bank.
    open_loop_eigs, closed_loop_eigs : ndarray
        Continuous plant and plant + filters eigenvalues.
    sampled_spectral_radius : float
        Of the ZOH-sampled closed loop (< 1, checked).
    """

    def __init__(
        self,
        *,
        targets: list[int],
        filters_d: tuple[NDArray, NDArray, NDArray],
        g_map: NDArray,
        sensor_to_mode: NDArray,
        period_s: float,
        v_max_v: ArrayLike,
    ) -> None:
        self.targets = list(targets)
        self.A_fd, self.B_fd, self.C_f = filters_d
        self.g_map = g_map
        self.sensor_to_mode = sensor_to_mode
        m = len(self.targets)
        self.omega_f_rad_s = self.zeta_f = self.gains = np.full(m, np.nan)
        self.gain_limits = np.full(m, np.nan)
        self.open_loop_eigs = self.closed_loop_eigs = np.empty(0, dtype=complex)
        self.sampled_spectral_radius = float("nan")
        super().__init__(period_s, v_max_v)
        if self.n_patches != g_map.shape[0]:
            raise ControllerDesignError("v_max_v", self.v_max_v.size, f"{g_map.shape[0]} limits")

    @classmethod
    def design(
        cls,
        plant: control.StateSpace,
        *,
        target_modes: Sequence[int],
        gains: ArrayLike,
        zeta_f: ArrayLike,
        period_s: float,
        v_max_v: ArrayLike,
        omega_f_rad_s: ArrayLike | None = None,
        sensor_to_mode: ArrayLike | None = None,
        g_map: ArrayLike | None = None,
    ) -> PPF:
        """Design and check PPF filters for ``target_modes`` of a named modal plant.

        Parameters
        ----------
        plant : control.StateSpace
            Named modal plant with sensor outputs ``s[*]``.
        target_modes : sequence of int
            Distinct mode indices in ``[0, n)``.
        gains : array_like
            ``g_i`` of Eq. 10 (>= 0), one per target or a scalar.
        zeta_f : array_like
            Filter damping ratios (> 0), one per target or a scalar.
        period_s : float
            Control period (s).
        v_max_v : array_like
            Per-patch voltage limits (V).
        omega_f_rad_s : array_like, optional
            Filter frequencies (rad/s); default ``w_i = sqrt(-A[qdot_i, q_i])``, the
            targeted mode's frequency for decoupled modal coordinates.
        sensor_to_mode : array_like (n, n_sensors), optional
            Default ``pinv(C_s[:, :n])``.
        g_map : array_like (np, m), optional
            Default ``pinv(B_v[qdot rows])[:, targets]``.
        """
        parts = parse_modal_plant(plant)
        n, period = parts.n_modes, as_period(period_s)
        targets = [int(i) for i in target_modes]
        if not targets or len(set(targets)) != len(targets) or min(targets) < 0:
            raise ControllerDesignError("target_modes", targets, f"distinct indices in [0, {n})")
        if max(targets) >= n:
            raise ControllerDesignError("target_modes", targets, f"distinct indices in [0, {n})")
        m = len(targets)
        omega_sq = np.array([-parts.A[n + i, i] for i in targets])  # -A[qdot_i, q_i]
        if np.any(omega_sq <= 0.0):
            raise ControllerDesignError(
                "plant.A", omega_sq.tolist(), "-A[qdot_i, q_i] > 0 for every targeted mode"
            )
        if omega_f_rad_s is None:
            omega_f = np.sqrt(omega_sq)
        else:
            omega_f = _per_target(omega_f_rad_s, m, "omega_f_rad_s", allow_zero=False)
        zeta = _per_target(zeta_f, m, "zeta_f", allow_zero=False)
        g = _per_target(gains, m, "gains", allow_zero=True)
        c_s, d_s = parts.sensors()
        if sensor_to_mode is None:
            t_map = scipy.linalg.pinv(c_s[:, :n])
        else:
            t_map = np.asarray(sensor_to_mode, dtype=float)
        if t_map.shape != (n, c_s.shape[0]) or not np.all(np.isfinite(t_map)):
            raise ControllerDesignError(
                "sensor_to_mode", t_map.shape, f"a finite ({n}, {c_s.shape[0]}) matrix"
            )
        b_acc = parts.B_v[parts.qdot_rows, :]
        if g_map is None:
            gm = scipy.linalg.pinv(b_acc)[:, targets]
        else:
            gm = np.asarray(g_map, dtype=float)
        if gm.shape != (parts.n_patches, m) or not np.all(np.isfinite(gm)):
            raise ControllerDesignError(
                "g_map", gm.shape, f"a finite ({parts.n_patches}, {m}) matrix"
            )
        # 1. classical single-mode static condition
        b_coup = (b_acc @ gm)[targets, np.arange(m)]
        e_coup = (t_map @ c_s[:, :n])[targets, targets]
        loop = b_coup * e_coup
        with np.errstate(divide="ignore"):
            limits = np.where(loop > 0.0, omega_sq * omega_f**2 / loop, np.inf)
        for j, i in enumerate(targets):
            if not g[j] < limits[j]:
                raise ControllerDesignError(
                    f"gains[{j}]",
                    float(g[j]),
                    f"< {limits[j]:.6g} = w^2 * omega_f^2 / (b*e) for mode {i} "
                    f"(w = {np.sqrt(omega_sq[j]):.6g} rad/s, omega_f = {omega_f[j]:.6g} rad/s, "
                    f"b*e = {loop[j]:.6g}); the static stiffness would turn negative",
                )
        # 2. continuous closed loop, plant + filters
        a_f, b_f, c_f = filter_bank(omega_f, zeta, g)
        sel = np.eye(n)[targets, :]
        v_of_z = gm @ c_f
        a_cl = np.block(
            [
                [parts.A, parts.B_v @ v_of_z],
                [b_f @ sel @ t_map @ c_s, a_f + b_f @ sel @ t_map @ d_s @ v_of_z],
            ]
        )
        check_continuous_loop(a_cl, "gains", g.tolist(), "PPF")
        # 3. sampled closed loop (ZOH plant, ZOH filters, output from the state before update)
        a_d, b_d = zoh(parts.A, parts.B_v, period)
        a_fd, b_fd_eta = zoh(a_f, b_f, period)
        b_fd = b_fd_eta @ sel @ t_map
        a_cl_d = np.block([[a_d, b_d @ v_of_z], [b_fd @ c_s, a_fd + b_fd @ d_s @ v_of_z]])
        rho = check_sampled_loop(a_cl_d, period, "PPF")
        ctrl = cls(
            targets=targets,
            filters_d=(a_fd, b_fd_eta, c_f),
            g_map=gm,
            sensor_to_mode=t_map,
            period_s=period,
            v_max_v=v_max_v,
        )
        ctrl.omega_f_rad_s, ctrl.zeta_f, ctrl.gains, ctrl.gain_limits = omega_f, zeta, g, limits
        ctrl.open_loop_eigs = np.linalg.eigvals(parts.A)
        ctrl.closed_loop_eigs = np.linalg.eigvals(a_cl)
        ctrl.sampled_spectral_radius = rho
        return ctrl

    def sampled_closed_loop_eigs_on(self, plant: control.StateSpace) -> NDArray[np.complex128]:
        """Continuous-equivalent eigenvalues ``log(z) / T`` of this controller's sampled loop
        on another named modal plant with the same patches and sensors (e.g. the same wing
        with more assumed modes, which the 2 + 2-mode design model misses: the residual
        flexibility of the collocated loop moves its poles by a few percent)."""
        parts = parse_modal_plant(plant)
        a_d, b_d = zoh(parts.A, parts.B_v, self.period_s)
        c_s, d_s = parts.sensors()
        sel = np.eye(self.sensor_to_mode.shape[0])[self.targets, :]
        b_f = self.B_fd @ sel @ self.sensor_to_mode
        v_of_z = self.g_map @ self.C_f
        a_cl = np.block([[a_d, b_d @ v_of_z], [b_f @ c_s, self.A_fd + b_f @ d_s @ v_of_z]])
        return np.log(np.linalg.eigvals(a_cl).astype(complex)) / self.period_s

    def _reset_state(self) -> None:
        self._z = np.zeros(self.A_fd.shape[0])

    def modal_estimate(self, sensor: NDArray[np.float64]) -> NDArray[np.float64]:
        """Estimated targeted modal coordinates ``eta`` from sensor signals."""
        return (self.sensor_to_mode @ sensor)[self.targets]

    def _command(self, measurement: Mapping[str, NDArray[np.float64]]) -> np.ndarray:
        s = get_signal(measurement, "sensor", self.sensor_to_mode.shape[1], finite=True)
        v = self.g_map @ (self.C_f @ self._z)
        self._z = self.A_fd @ self._z + self.B_fd @ self.modal_estimate(s)
        return v
