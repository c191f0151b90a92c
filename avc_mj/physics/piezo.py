"""Tilted piezo patches: per-volt bending and twisting actions, added stiffness, sensors.

A patch of length L_p, width w_p and thickness t_p is bonded on the upper surface of a section
of depth h, its long axis at angle β to the span. A voltage V induces the strain
Λ = d31 V / t_p along the long axis (thesis Eq. 2.13); in span/chord axes this is
ε_x = Λ cos²β and γ_xy = 2 Λ sinβ cosβ (Eq. 2.14). With the patch taken as an isotropic
layer (E_p, G_p) the stresses are σ_x = E_p Λ cos²β and τ_xy = 2 G_p Λ sinβ cosβ (Eq. 2.16), and
the virtual work (Eq. 2.18) gives, per unit span of patch,

    bending moment per volt   m_b = E_p (d31 / t_p) cos²β · S
    twisting moment per volt  m_t = κ · 2 G_p (d31 / t_p) sinβ cosβ · S

with S = A_cut (h + t_p)/2 the first moment, about the mid-plane, of the patch cut by a plane
normal to the span (A_cut = t_p w_p / cos β), and κ = 1 for beam kinematics (γ_xy = −z θ′,
the thesis's) or 2 for Kirchhoff-plate kinematics (γ_xy = −2 z θ′). The generalized force on a
mode is m_b [φ′]_{s1}^{s2} and m_t [ψ]_{s1}^{s2} over the patch's spanwise extent.
See docs/theory.md, "Tilted patches", for the derivation and the thesis reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from avc_mj.config.wing import PatchSet, Structure


@dataclass(frozen=True)
class PatchActions:
    """Per-volt actions and geometry of every patch of a :class:`PatchSet`."""

    bounds_m: np.ndarray  # (np, 2) spanwise [start, end]
    bending_nm_per_v: np.ndarray  # (np,) m_b: bending moment per volt
    twist_nm_per_v: np.ndarray  # (np,) m_t: twisting moment per volt
    v_max_v: np.ndarray  # (np,) voltage limit
    ei_added_nm2: np.ndarray  # (np,) bending stiffness each patch adds where it lies
    gj_added_nm2: np.ndarray  # (np,) torsional stiffness each patch adds where it lies

    @property
    def count(self) -> int:
        return len(self.bending_nm_per_v)

    @property
    def moment_per_volt_nm(self) -> np.ndarray:
        """|(m_b, m_t)|: the actuator gear (moment per volt) used by the MuJoCo model."""
        return np.hypot(self.bending_nm_per_v, self.twist_nm_per_v)

    @property
    def labels(self) -> list[str]:
        return [f"patch{k + 1}" for k in range(self.count)]


def patch_actions(patches: PatchSet, structure: Structure) -> PatchActions:
    """Per-volt bending/twist moments, voltage limits and added stiffness of each patch."""
    bounds = patches.bounds_m()
    mid = bounds.mean(axis=1)
    h = np.array([structure.section_at(float(s)).thickness_m for s in mid])
    beta = patches.angle_rad
    cos_b, sin_b = math.cos(beta), math.sin(beta)
    tp = patches.thickness_m
    a_cut = tp * patches.width_m / cos_b
    first_moment = a_cut * (h + tp) / 2.0  # S = ∫ z dA over the cut
    # second moment ∫ z² dA over the cut: w_cut [(h/2 + t_p)³ − (h/2)³]/3
    second_moment = (patches.width_m / cos_b) * ((h / 2 + tp) ** 3 - (h / 2) ** 3) / 3.0
    strain_per_volt = patches.d31_m_v / tp
    kappa = 1.0 if patches.twist_kinematics == "beam" else 2.0
    m_b = patches.youngs_modulus_pa * strain_per_volt * cos_b**2 * first_moment
    m_t = kappa * 2.0 * patches.shear_modulus_pa * strain_per_volt * sin_b * cos_b * first_moment
    n = patches.count
    if patches.include_stiffness:
        ei_add = patches.youngs_modulus_pa * second_moment
        gj_add = kappa**2 * patches.shear_modulus_pa * second_moment
    else:
        ei_add = np.zeros(n)
        gj_add = np.zeros(n)
    return PatchActions(
        bounds_m=bounds,
        bending_nm_per_v=np.broadcast_to(m_b, (n,)).copy(),
        twist_nm_per_v=np.broadcast_to(m_t, (n,)).copy(),
        v_max_v=np.full(n, patches.v_max_v),
        ei_added_nm2=np.broadcast_to(ei_add, (n,)).copy(),
        gj_added_nm2=np.broadcast_to(gj_add, (n,)).copy(),
    )


def added_stiffness_at(actions: PatchActions, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bending and torsional stiffness the patches add at stations ``s_m`` (N·m²)."""
    s = np.asarray(s_m, dtype=float)[..., None]
    inside = (s >= actions.bounds_m[:, 0]) & (s < actions.bounds_m[:, 1])
    return inside @ actions.ei_added_nm2, inside @ actions.gj_added_nm2


def cell_coverage(actions: PatchActions, cell_edges_m: np.ndarray) -> np.ndarray:
    """Fraction of each cell [edges[i], edges[i+1]] covered by each patch: (np, ncell)."""
    lo = np.maximum(actions.bounds_m[:, :1], cell_edges_m[None, :-1])
    hi = np.minimum(actions.bounds_m[:, 1:], cell_edges_m[None, 1:])
    return np.clip(hi - lo, 0.0, None) / np.diff(cell_edges_m)[None, :]
