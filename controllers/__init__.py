"""Control laws for flexible wings with piezo patches (numpy, scipy, python-control only).

Every controller is designed once, then called as ``controller(t_s, measurement)`` at its
period (zero-order hold) and returns clipped patch voltages (V); see
:class:`controllers.base.Controller`.
"""

from .base import (
    ClipReport,
    Controller,
    ControllerDesignError,
    ControllerError,
    MeasurementError,
    ModalPlant,
    SampledController,
    clip_to_limits,
    parse_modal_plant,
)
from .estimators import KalmanEstimator
from .lqr import LQR, KalmanNoise, LQRWeights, lqr_weighting
from .piezo_damping import PiezoDamping, max_psi_for_limits
from .ppf import PPF

__all__ = [
    "LQR",
    "PPF",
    "ClipReport",
    "Controller",
    "ControllerDesignError",
    "ControllerError",
    "KalmanEstimator",
    "KalmanNoise",
    "LQRWeights",
    "MeasurementError",
    "ModalPlant",
    "PiezoDamping",
    "SampledController",
    "clip_to_limits",
    "lqr_weighting",
    "max_psi_for_limits",
    "parse_modal_plant",
]
