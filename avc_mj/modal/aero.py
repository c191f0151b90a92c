"""Aerodynamic matrices of the modal model, projected from :mod:`avc_mj.physics.aero`.

The strip derivatives come from :func:`avc_mj.physics.aero.strip_loads_linear` (the very function the
MuJoCo callback evaluates), sampled at the modal model's quadrature stations, and are
projected on the shapes: with L = L_θ θ + L_θ̇ θ̇ + L_ẇ ẇ + L_g w_g + L₀ (and M likewise),

    F_K = [[0, ∫φ L_θ ψᵀ], [0, ∫ψ M_θ ψᵀ]]
    F_D = [[∫φ L_ẇ φᵀ, ∫φ L_θ̇ ψᵀ], [∫ψ M_ẇ φᵀ, ∫ψ M_θ̇ ψᵀ]]
    f_g = [∫φ L_g f(s) ds; ∫ψ M_g f(s) ds],   f₀ = [∫φ L₀; ∫ψ M₀]

so that M q̈ + (D − F_D) q̇ + (K − F_K) q = f₀ + f_g w_g(t) + ... (f(s): spanwise gust factor).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from avc_mj.config.aero import AeroParams
from avc_mj.modal.model import ModalModel
from avc_mj.physics.aero import strip_loads_linear, strip_loads_steady
from avc_mj.physics.gusts import SpanwiseDistribution


@dataclass(frozen=True)
class ModalAero:
    """Generalized aerodynamic stiffness/damping (added to K and D), gust and steady forces."""

    k_aero: np.ndarray  # (n, n) = −F_K
    d_aero: np.ndarray  # (n, n) = −F_D
    gust_force: np.ndarray  # (n,) per m/s of gust at f(s) = 1
    steady_force: np.ndarray  # (n,) at zero deformation


def modal_aero(
    model: ModalModel,
    params: AeroParams,
    spanwise: SpanwiseDistribution | None = None,
) -> ModalAero:
    """Project the strip-theory derivatives on the modal model's shapes."""
    s, w = model.quad.s_m, model.quad.weight_m
    props = model.section_arrays(s)
    chord, ea = props["chord_m"], props["elastic_axis_chord"]
    der = strip_loads_linear(params, chord, ea)
    phi, psi = model.bending_shapes(s), model.torsion_shapes(s)
    nb = model.nb
    n = model.n
    FK = np.zeros((n, n))
    FD = np.zeros((n, n))
    FK[:nb, nb:] = (phi * (w * der.dlift_dtwist)) @ psi.T
    FK[nb:, nb:] = (psi * (w * der.dmoment_dtwist)) @ psi.T
    FD[:nb, :nb] = (phi * (w * der.dlift_dplunge_rate)) @ phi.T
    FD[:nb, nb:] = (phi * (w * der.dlift_dtwist_rate)) @ psi.T
    FD[nb:, :nb] = (psi * (w * der.dmoment_dplunge_rate)) @ phi.T
    FD[nb:, nb:] = (psi * (w * der.dmoment_dtwist_rate)) @ psi.T
    f = (spanwise or SpanwiseDistribution("uniform")).factor(s / model.span_m)
    gust = np.concatenate([phi @ (w * der.dlift_dgust * f), psi @ (w * der.dmoment_dgust * f)])
    mask = params.aileron.coverage(_edges_of(s)) if params.aileron is not None else None
    steady = strip_loads_steady(params, chord, ea, mask)
    f0 = np.concatenate([phi @ (w * steady.lift_n_per_m), psi @ (w * steady.moment_nm_per_m)])
    return ModalAero(-FK, -FD, gust, f0)


def _edges_of(s: np.ndarray) -> np.ndarray:
    """Cell edges around sorted quadrature stations (for aileron coverage fractions)."""
    mid = 0.5 * (s[1:] + s[:-1])
    return np.concatenate([[2 * s[0] - mid[0]], mid, [2 * s[-1] - mid[-1]]])


def aeroelastic_state_space(
    model: ModalModel,
    params: AeroParams,
    spanwise: SpanwiseDistribution | None = None,
    name: str | None = None,
) -> control.StateSpace:
    """The modal state space at a flight condition, with a gust input ``w_gust`` (m/s).

    Inputs: ``V[k]``, ``F_tip``, ``T_tip``, ``w_gust``; states and outputs as
    :meth:`ModalModel.state_space`. The steady load f₀ is not an input: it sets the trim
    deflection, see :func:`trim_deflection`.
    """
    aero = modal_aero(model, params, spanwise)
    base = model.state_space(aero.k_aero, aero.d_aero, name=name)
    n = model.n
    b_gust = np.concatenate([np.zeros(n), np.linalg.solve(model.M, aero.gust_force)])
    B = np.column_stack([base.B, b_gust])
    D = np.column_stack([base.D, np.zeros(base.D.shape[0])])
    return control.ss(
        base.A,
        B,
        base.C,
        D,
        states=base.state_labels,
        inputs=list(base.input_labels) + ["w_gust"],
        outputs=base.output_labels,
        name=base.name,
    )


def trim_deflection(model: ModalModel, params: AeroParams) -> np.ndarray:
    """Static modal coordinates under the steady aerodynamic load: (K + K_aero) q₀ = f₀."""
    aero = modal_aero(model, params)
    return np.linalg.solve(model.K + aero.k_aero, aero.steady_force)
