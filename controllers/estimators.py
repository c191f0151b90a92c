"""State estimation: a steady-state discrete Kalman filter.

``KalmanEstimator`` reconstructs the full plant state (``[q; qdot]`` and any extra states)
from the patch sensor outputs ``s[*]`` of a named plant (see
:func:`controllers.base.parse_modal_plant`), discretised with a zero-order hold at the
control period.
"""

from __future__ import annotations

import control
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from .base import (
    ControllerDesignError,
    MeasurementError,
    as_period,
    parse_modal_plant,
)


class KalmanEstimator:
    """Steady-state discrete Kalman filter on the patch sensors ``s[*]`` of a modal plant.

    Model: the plant is discretised with a zero-order hold at ``period_s``
    (``control.c2d(..., "zoh")``). Process noise enters through the plant's disturbance
    inputs (every input that is not ``V[*]``, e.g. ``F_tip``, ``T_tip``) as white noise of
    continuous intensity ``W`` held over each period, hence discrete covariance
    ``W / period_s`` on the ZOH disturbance columns. Sensor noise of continuous intensity
    ``V`` averaged over a period has covariance ``V / period_s``. The gain comes from
    ``control.dlqe``.

    Parameters
    ----------
    plant : control.StateSpace
        Named modal plant (continuous time).
    period_s : float
        Sampling period (s).
    process_noise_intensity : array_like
        One intensity per disturbance input, in (input unit)^2 * s, e.g. N^2 s for
        ``F_tip``; a scalar applies to all. Larger values trust the sensors more.
    sensor_noise_intensity : array_like
        One intensity per sensor ``s[*]``, in (sensor unit)^2 * s; a scalar applies to all.

    Attributes
    ----------
    A_d, B_d : ndarray
        ZOH state matrix and voltage-input matrix.
    C, D : ndarray
        Sensor rows and their feedthrough from ``V[*]``.
    L_predict : ndarray
        One-step predictor gain from ``control.dlqe``, ``L = A_d P C^T (C P C^T + R)^-1``.
    L_current : ndarray
        Measurement-update gain ``P C^T (C P C^T + R)^-1`` (so ``L_predict = A_d L_current``).
    P : ndarray
        Steady-state prior error covariance.
    estimator_eigs : ndarray
        Eigenvalues of ``A_d - L_predict C`` (inside the unit circle).
    """

    def __init__(
        self,
        plant: control.StateSpace,
        *,
        period_s: float,
        process_noise_intensity: ArrayLike,
        sensor_noise_intensity: ArrayLike,
    ) -> None:
        parts = parse_modal_plant(plant)
        self.period_s = as_period(period_s)
        c_s, d_s = parts.sensors()
        if not parts.disturbance_columns:
            raise ControllerDesignError(
                "plant inputs", list(plant.input_labels), "at least one disturbance input"
            )
        w = _intensities(process_noise_intensity, parts.B_d.shape[1], "process_noise_intensity")
        v = _intensities(sensor_noise_intensity, c_s.shape[0], "sensor_noise_intensity")
        n_v = parts.n_patches
        sys_d = control.c2d(
            control.ss(parts.A, np.hstack([parts.B_v, parts.B_d]), c_s, 0.0), self.period_s, "zoh"
        )
        a_d = np.asarray(sys_d.A)
        b_all = np.asarray(sys_d.B)
        self.A_d = a_d
        self.B_d = b_all[:, :n_v]
        g_d = b_all[:, n_v:]
        self.C = c_s
        self.D = d_s
        qn = np.diag(w / self.period_s)
        rn = np.diag(v / self.period_s)
        # G QN Gᵀ formed here and symmetrised: python-control's own product can come out
        # asymmetric by round-off, which its Riccati solver then refuses
        q_state = g_d @ qn @ g_d.T
        q_state = 0.5 * (q_state + q_state.T)
        try:
            l_pred, p, eigs = control.dlqe(a_d, np.eye(a_d.shape[0]), c_s, q_state, rn)
        except Exception as exc:  # python-control raises several types on a failed DARE
            raise ControllerDesignError(
                "plant", "sensor/noise model", f"a detectable pair (A, C_s): {exc}"
            ) from exc
        self.L_predict = np.asarray(l_pred)
        self.P = np.asarray(p)
        s_cov = c_s @ self.P @ c_s.T + rn
        self.L_current = scipy.linalg.solve(s_cov, c_s @ self.P, assume_a="pos").T
        self.estimator_eigs = np.asarray(eigs)
        self.n_states = a_d.shape[0]
        self.reset()

    def reset(self, x0: ArrayLike | None = None) -> None:
        """Restart from the estimate ``x0`` (default zeros) with no prediction yet."""
        self._x = np.zeros(self.n_states) if x0 is None else np.asarray(x0, float).copy()
        if self._x.shape != (self.n_states,):
            raise ControllerDesignError("x0", self._x.shape, f"shape ({self.n_states},)")
        self._started = False

    @property
    def estimate(self) -> NDArray[np.float64]:
        """Latest filtered state estimate ``[q; qdot]``."""
        return self._x.copy()

    def update(self, y: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """One filter step: predict over the last period, correct with ``y``.

        Parameters
        ----------
        y : array_like, shape (n_sensors,)
            Sensor outputs ``s[*]`` sampled now.
        u : array_like, shape (np,)
            Voltages held over the period that ends now (ZOH); they also drive the sensor
            feedthrough at this instant. At the first call after a reset there is no
            prediction step (the estimate starts from ``x0``).

        Returns
        -------
        ndarray, shape (2n,)
            Filtered estimate ``x[k|k]``.
        """
        y_arr = np.asarray(y, dtype=float).reshape(-1)
        u_arr = np.asarray(u, dtype=float).reshape(-1)
        if y_arr.size != self.C.shape[0] or not np.all(np.isfinite(y_arr)):
            raise MeasurementError("y", y_arr.tolist(), f"{self.C.shape[0]} finite values")
        if u_arr.size != self.B_d.shape[1] or not np.all(np.isfinite(u_arr)):
            raise MeasurementError("u", u_arr.tolist(), f"{self.B_d.shape[1]} finite values")
        if self._started:
            x_pred = self.A_d @ self._x + self.B_d @ u_arr
        else:
            x_pred = self._x
            self._started = True
        innovation = y_arr - self.C @ x_pred - self.D @ u_arr
        self._x = x_pred + self.L_current @ innovation
        return self._x.copy()


def _intensities(value: ArrayLike, size: int, field_name: str) -> NDArray[np.float64]:
    """Validate a vector of noise intensities (scalar broadcast), all finite and > 0."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(size, float(v))
    if v.shape != (size,) or not np.all(np.isfinite(v)) or np.any(v <= 0.0):
        raise ControllerDesignError(
            field_name, np.asarray(value).tolist(), f"{size} finite values > 0 (or one scalar)"
        )
    return v
