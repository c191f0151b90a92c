"""Aeroelastic stability: eigenvalues against flight speed, divergence and flutter.

Both models are analysed the same way (docs/stability.md):

- **modal**: the eigenvalues of ``aeroelastic_state_space(ModalModel, params).A`` with
  :data:`DEFAULT_BENDING_MODES` + :data:`DEFAULT_TORSION_MODES` assumed modes (more than a
  wing file's control-design count, so that the truncation error of the flutter speed is
  below 0.1 % on the shipped wings, see docs/stability.md);
- **mujoco**: the wing is built once; per speed only ``params.speed_m_s`` changes
  (``dataclasses.replace``), a new :class:`~avc_mj.mj.aero_callback.AeroCallback` is installed and
  :func:`~avc_mj.mj.linearize.linearize` differentiates the MuJoCo step with it, so the
  callback itself is what is analysed.

Both are linearised about the undeformed wing at zero lift: the steady terms of the
``[aero]`` table (incidence, ``cl0``, ``alpha_0``, ``cm0_ac``, aileron deflection) are set to
zero, so that the undeformed wing is an equilibrium of the MuJoCo model too; the drag
``cd0`` is kept (it keeps that equilibrium and, in MuJoCo only, couples flap and twist).
With a :class:`Preload` (tip dead load, root angle of attack, gravity) the MuJoCo wing is
linearised about its static aeroelastic equilibrium at each speed instead
(:func:`avc_mj.mj.unsteady.deformed_equilibrium`); the modal model stays linear about the
undeformed wing. Either theory (``[aero] theory``, overridable); the modal model can also be
solved by the p-k method (:mod:`avc_mj.analysis.pk`, ``method="pk"``).

An indicator per instability is positive when unstable: flutter, the largest real part of
an oscillatory eigenvalue; divergence, ``-det(I + K⁻¹ K_aero)`` for the modal model and the
largest real eigenvalue of A for MuJoCo. The first sign change along the sweep brackets the
critical speed, which :func:`scipy.optimize.bisect` then refines to ``resolution_m_s``; a
sweep already unstable at its first speed reports that (``below_first_speed``).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np
import scipy.optimize

from avc_mj.config.aero import THEORIES, AeroParams
from avc_mj.config.wing import WingConfig
from avc_mj.core.errors import ArgumentError, AvcMjError, ConfigError
from avc_mj.modal.aero import aeroelastic_state_space, modal_aero
from avc_mj.modal.model import ModalModel
from avc_mj.physics.sections import WingSections

MODELS = ("modal", "mujoco")
#: Solution methods of the modal model: time-domain eigenvalues or the p-k method.
METHODS = ("eig", "pk")
#: Reduced frequency k = ω b / V above which quasi-steady strip theory is out of its range
#: (a warning is issued for a quasi-steady flutter point beyond it; docs/stability.md).
QUASI_STEADY_K_LIMIT = 0.1

#: Assumed modes of the stability analysis. Measured truncation (docs/stability.md): on the
#: shipped UAV wing (patch stiffness steps every 0.1 m) the flutter speed with 8 + 20 modes
#: is within 0.05 % of 40 + 40 modes; on uniform wings 2 + 2 modes are already converged.
DEFAULT_BENDING_MODES = 8
DEFAULT_TORSION_MODES = 20
#: Bisection tolerance on a critical speed, m/s.
DEFAULT_RESOLUTION_M_S = 0.01
#: Default sweep: ``DEFAULT_SWEEP_POINTS`` speeds from 0.1 V to 4 V of the file's speed V.
DEFAULT_SWEEP_FRACTIONS = (0.1, 4.0)
DEFAULT_SWEEP_POINTS = 40
#: An eigenvalue counts as oscillatory when |Im λ| > this × max(|λ|, 1 s⁻¹) (numerical
#: threshold: LAPACK returns real eigenvalues with Im = 0 exactly).
COMPLEX_TOLERANCE = 1e-9
#: An oscillatory eigenvalue counts as unstable when Re λ > this × |λ| (numerical threshold:
#: the modes that no air load reaches, e.g. the in-plane modes of an undamped wing without
#: drag, are neutral, and round-off puts their Re λ at ±1e-15 |λ|; the finite-difference
#: linearisation of MuJoCo is good to ~1e-10 relative).
NEUTRAL_TOLERANCE = 1e-8
#: Indicator value when no eigenvalue of the kind exists (only its sign is ever used).
_NO_EIGENVALUE = -1.0


# ---------------------------------------------------------------------------------------
# the two eigenvalue systems
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Preload:
    """Static loads to linearise the MuJoCo wing about (all zero: the undeformed wing).

    Attributes
    ----------
    tip_load_n : float
        Vertical (world +z) dead load at the tip, N.
    root_aoa_rad : float
        Rigid angle of attack of the wing (the ``[aero]`` incidence), rad.
    gravity_m_s2 : float
        Gravity along −z, m/s² (e.g. :data:`avc_mj.config.aero.ISA_G0_M_S2`).
    """

    tip_load_n: float = 0.0
    root_aoa_rad: float = 0.0
    gravity_m_s2: float = 0.0

    def __post_init__(self) -> None:
        for name in ("tip_load_n", "root_aoa_rad", "gravity_m_s2"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise ArgumentError(name, value, "a finite number")
        if self.gravity_m_s2 < 0.0:
            raise ArgumentError("gravity_m_s2", self.gravity_m_s2, ">= 0 (along -z)")

    @property
    def active(self) -> bool:
        return bool(self.tip_load_n or self.root_aoa_rad or self.gravity_m_s2)


def _aero_of(
    wing: WingConfig,
    theory: str | None = None,
    rho_kg_m3: float | None = None,
    root_aoa_rad: float = 0.0,
) -> AeroParams:
    if wing.aero is None:
        raise ConfigError(wing.source, "aero", None, "an [aero] table (air density, lift slope)")
    params = replace(
        wing.aero,
        root_incidence_rad=float(root_aoa_rad),
        zero_lift_angle_rad=0.0,
        cl0=0.0,
        cm0_ac=0.0,
        aileron=None,
    )
    if theory is not None:
        if theory not in THEORIES:
            raise ArgumentError("theory", theory, f"one of {THEORIES}")
        params = replace(params, theory=theory)
    if rho_kg_m3 is not None:
        if not (
            isinstance(rho_kg_m3, int | float) and rho_kg_m3 > 0.0 and math.isfinite(rho_kg_m3)
        ):
            raise ArgumentError("rho_kg_m3", rho_kg_m3, "a density > 0, kg/m^3")
        params = replace(params, rho_kg_m3=float(rho_kg_m3))
    return params


def _positive_int(name: str, value: int | None, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ArgumentError(name, value, "a positive integer")


def _is_oscillatory(lam: np.ndarray) -> np.ndarray:
    return np.abs(lam.imag) > COMPLEX_TOLERANCE * np.maximum(np.abs(lam), 1.0)


def _critical(lam: np.ndarray, oscillatory: bool) -> complex | None:
    """The eigenvalue of the kind (oscillatory or real) with the largest real part."""
    sel = lam[_is_oscillatory(lam) == oscillatory]
    if oscillatory:
        sel = sel[sel.imag > 0]
        score = sel.real - NEUTRAL_TOLERANCE * np.abs(sel)
        return complex(sel[np.argmax(score)]) if sel.size else None
    return complex(sel[np.argmax(sel.real)]) if sel.size else None


def flutter_indicator(eigenvalues: np.ndarray) -> float:
    """Largest Re λ − :data:`NEUTRAL_TOLERANCE` |λ| of an oscillatory eigenvalue, 1/s
    (positive: flutter)."""
    lam = _critical(np.asarray(eigenvalues, dtype=complex), oscillatory=True)
    return _NO_EIGENVALUE if lam is None else lam.real - NEUTRAL_TOLERANCE * abs(lam)


def real_root_indicator(eigenvalues: np.ndarray) -> float:
    """Largest real eigenvalue, 1/s (positive: static divergence)."""
    lam = _critical(np.asarray(eigenvalues, dtype=complex), oscillatory=False)
    return _NO_EIGENVALUE if lam is None else lam.real


class _System:
    """Eigenvalues of one model against speed, memoised per speed.

    ``theory`` and ``rho_kg_m3`` override the wing file's ``[aero]`` values.
    """

    name = ""
    method = "eig"

    def __init__(
        self,
        wing: WingConfig,
        theory: str | None = None,
        rho_kg_m3: float | None = None,
        root_aoa_rad: float = 0.0,
    ) -> None:
        self.wing = wing
        self.params = _aero_of(wing, theory, rho_kg_m3, root_aoa_rad)
        self._memo: dict[float, np.ndarray] = {}
        sections = WingSections(wing)
        q = sections.quadrature
        self.reference_semichord_m = float(
            np.sum(q.weight_m * sections.arrays(q.s_m)["chord_m"]) / (2.0 * wing.span_m)
        )

    def tip_displacement_m(self, speed_m_s: float) -> float | None:
        """Equilibrium tip displacement the model is linearised about (None: undeformed)."""
        return None

    def structural_modes(self) -> tuple[np.ndarray, list[str]]:
        """Undamped structural frequencies (rad/s, ascending) and their kinds."""
        raise NotImplementedError

    def params_at(self, speed_m_s: float) -> AeroParams:
        return replace(self.params, speed_m_s=float(speed_m_s))

    def eigenvalues(self, speed_m_s: float) -> np.ndarray:
        """All eigenvalues of the linear aeroelastic model at ``speed_m_s``."""
        key = float(speed_m_s)
        if key not in self._memo:
            self._memo[key] = np.linalg.eigvals(self._state_matrix(key))
        return self._memo[key]

    def _state_matrix(self, speed_m_s: float) -> np.ndarray:
        raise NotImplementedError

    def flutter_indicator(self, speed_m_s: float) -> float:
        return flutter_indicator(self.eigenvalues(speed_m_s))

    def divergence_indicator(self, speed_m_s: float) -> float:
        return real_root_indicator(self.eigenvalues(speed_m_s))


class ModalSystem(_System):
    """The modal model (:class:`~avc_mj.modal.model.ModalModel`) with strip-theory matrices.

    The model is linear about the undeformed wing: a ``preload`` does not change its
    eigenvalues; it only gives :meth:`tip_displacement_m`, the linear static tip deflection
    (K + K_aero(V)) q = f, f the tip load, the steady lift of the root angle and the weight
    (to set beside the MuJoCo chain's geometrically exact equilibrium).
    """

    name = "modal"

    def __init__(
        self,
        wing: WingConfig,
        n_bending: int = DEFAULT_BENDING_MODES,
        n_torsion: int = DEFAULT_TORSION_MODES,
        theory: str | None = None,
        rho_kg_m3: float | None = None,
        preload: Preload | None = None,
    ) -> None:
        self.preload = preload or Preload()
        if not isinstance(self.preload, Preload):
            raise ArgumentError("preload", preload, "a Preload or None")
        super().__init__(wing, theory, rho_kg_m3, self.preload.root_aoa_rad)
        _positive_int("n_bending", n_bending)
        _positive_int("n_torsion", n_torsion)
        self.model = ModalModel(wing, n_bending, n_torsion)

    def tip_displacement_m(self, speed_m_s: float) -> float | None:
        if not self.preload.active:
            return None
        mm = self.model
        aero = modal_aero(mm, self.params_at(speed_m_s))
        s, w = mm.quad.s_m, mm.quad.weight_m
        p = mm.section_arrays(s)
        g = self.preload.gravity_m_s2
        weight = np.concatenate(
            [
                -g * mm.bending_shapes(s) @ (w * p["mass_kg_m"]),
                g * mm.torsion_shapes(s) @ (w * p["mass_kg_m"] * p["cg_offset_m"]),
            ]
        )
        f = aero.steady_force + weight + mm.b_tip_force * self.preload.tip_load_n
        q = np.linalg.solve(mm.K + aero.k_aero, f)
        w_tip, _ = mm.displacement_maps(np.array([mm.span_m]))
        return float(w_tip[0] @ q)

    def _state_matrix(self, speed_m_s: float) -> np.ndarray:
        return aeroelastic_state_space(self.model, self.params_at(speed_m_s)).A

    def structural_modes(self) -> tuple[np.ndarray, list[str]]:
        """Modes named after the family holding most of their kinetic energy."""
        mm = self.model
        idx = {"bending": np.arange(mm.nb), "torsion": np.arange(mm.nb, mm.n)}
        omega = np.array([mo.omega_rad_s for mo in mm.modes])
        return omega, [_dominant(mo.vector, mm.M, idx) for mo in mm.modes]

    def divergence_indicator(self, speed_m_s: float) -> float:
        """``-det(I + K⁻¹ K_aero)``: −1 at V = 0, positive once K + K_aero is singular."""
        k = self.model.K
        k_aero = modal_aero(self.model, self.params_at(speed_m_s)).k_aero
        return -float(np.linalg.det(np.linalg.solve(k, k + k_aero)))


class PkModalSystem(ModalSystem):
    """The modal model solved by the p-k method (:class:`avc_mj.analysis.pk.PkSystem`):
    one root per structural mode; unsteady theory whatever the file says."""

    method = "pk"

    def __init__(
        self,
        wing: WingConfig,
        n_bending: int = DEFAULT_BENDING_MODES,
        n_torsion: int = DEFAULT_TORSION_MODES,
        rho_kg_m3: float | None = None,
        c_function: str = "theodorsen",
        preload: Preload | None = None,
    ) -> None:
        from avc_mj.analysis.pk import PkSystem

        super().__init__(wing, n_bending, n_torsion, "unsteady", rho_kg_m3, preload)
        self.pk = PkSystem(wing, self.params, n_bending, n_torsion, c_function)
        self.model = self.pk.model

    def eigenvalues(self, speed_m_s: float) -> np.ndarray:
        return self.pk.eigenvalues(speed_m_s)


class MujocoSystem(_System):
    """The MuJoCo wing, built once, linearised with the aerodynamic callback installed.

    With a :class:`Preload` the wing is built with its gravity and linearised about the
    static aeroelastic equilibrium at each speed (tip displacement: :meth:`tip_displacement_m`).
    """

    name = "mujoco"

    def __init__(
        self,
        wing: WingConfig,
        segments: int | None = None,
        theory: str | None = None,
        rho_kg_m3: float | None = None,
        preload: Preload | None = None,
    ) -> None:
        from avc_mj.mj.build import build_wing

        self.preload = preload or Preload()
        if not isinstance(self.preload, Preload):
            raise ArgumentError("preload", preload, "a Preload or None")
        super().__init__(wing, theory, rho_kg_m3, self.preload.root_aoa_rad)
        _positive_int("segments", segments, allow_none=True)
        # compiled before any callback is installed
        self.wm = build_wing(wing, segments, gravity_m_s2=self.preload.gravity_m_s2)
        if self.params.unsteady:
            from avc_mj.mj.unsteady import add_lag_states

            self.wm = add_lag_states(self.wm, self.params)
        self._tip: dict[float, float] = {}

    def _state_matrix(self, speed_m_s: float) -> np.ndarray:
        from avc_mj.mj.aero_callback import installed, make_callback
        from avc_mj.mj.linearize import linearize
        from avc_mj.mj.unsteady import deformed_equilibrium, with_tip_dead_load

        callback = make_callback(self.wm, self.params_at(speed_m_s))
        if not self.preload.active:
            with installed(callback):
                return linearize(self.wm).A
        callback = with_tip_dead_load(callback, self.preload.tip_load_n)
        qpos, act = deformed_equilibrium(callback)
        d = mujoco.MjData(self.wm.model)
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.wm.model, d)
        self._tip[float(speed_m_s)] = float(d.site_xpos[self.wm.tip_site_id][2])
        with installed(callback):
            return linearize(self.wm, qpos=qpos, act=act if self.wm.model.na else None).A

    def tip_displacement_m(self, speed_m_s: float) -> float | None:
        if not self.preload.active:
            return None
        self.eigenvalues(speed_m_s)
        return self._tip[float(speed_m_s)]

    def structural_modes(self) -> tuple[np.ndarray, list[str]]:
        from avc_mj.mj.integrator import stiffness_and_mass
        from avc_mj.mj.linearize import joint_modes

        omega, vec = joint_modes(self.wm)
        _, mass = stiffness_and_mass(self.wm.model)
        groups = {
            "bending": self.wm.flap_dof_adr,
            "torsion": self.wm.twist_dof_adr,
            "in-plane": self.wm.lag_dof_adr,
        }
        return omega, [_dominant(vec[:, k], mass, groups) for k in range(vec.shape[1])]


def _dominant(vector: np.ndarray, mass: np.ndarray, groups: dict[str, np.ndarray]) -> str:
    """The family (key of ``groups``: coordinate indices) with the largest share of the
    mode's kinetic energy vᵀ M v (cross terms left out)."""
    energy = {
        kind: float(vector[i] @ mass[np.ix_(i, i)] @ vector[i]) if len(i) else 0.0
        for kind, i in groups.items()
    }
    return max(energy, key=energy.get)


def make_system(
    wing: WingConfig,
    model: str = "modal",
    *,
    n_bending: int = DEFAULT_BENDING_MODES,
    n_torsion: int = DEFAULT_TORSION_MODES,
    segments: int | None = None,
    theory: str | None = None,
    rho_kg_m3: float | None = None,
    method: str = "eig",
    c_function: str = "theodorsen",
    preload: Preload | None = None,
) -> ModalSystem | MujocoSystem:
    """The eigenvalue system of ``model`` ("modal" or "mujoco") for ``wing``.

    ``method="pk"`` (modal only): the p-k method with ``c_function`` ("theodorsen" exact,
    "jones"); ``preload``: MuJoCo is linearised about the deformed equilibrium, the modal
    model reports its linear static tip deflection only.
    """
    if method not in METHODS:
        raise ArgumentError("method", method, f"one of {METHODS}")
    if model == "modal":
        if method == "pk":
            return PkModalSystem(wing, n_bending, n_torsion, rho_kg_m3, c_function, preload)
        return ModalSystem(wing, n_bending, n_torsion, theory, rho_kg_m3, preload)
    if model == "mujoco":
        if method == "pk":
            raise ArgumentError("method", method, "'eig' for the MuJoCo model (p-k is modal)")
        return MujocoSystem(wing, segments, theory, rho_kg_m3, preload)
    raise ArgumentError("model", model, f"one of {MODELS}")


def modal_eigs(
    wing: WingConfig,
    speed_m_s: float,
    n_bending: int = DEFAULT_BENDING_MODES,
    n_torsion: int = DEFAULT_TORSION_MODES,
) -> np.ndarray:
    """Eigenvalues (1/s) of the modal aeroelastic model at ``speed_m_s``."""
    return ModalSystem(wing, n_bending, n_torsion).eigenvalues(speed_m_s)


def mujoco_eigs(wing: WingConfig, speed_m_s: float, segments: int | None = None) -> np.ndarray:
    """Eigenvalues (1/s) of the linearised MuJoCo wing at ``speed_m_s`` (builds the wing;
    for many speeds use one :class:`MujocoSystem`)."""
    return MujocoSystem(wing, segments).eigenvalues(speed_m_s)


# ---------------------------------------------------------------------------------------
# sweeps and branch tracking
# ---------------------------------------------------------------------------------------


def track_branches(eigenvalue_rows: Sequence[np.ndarray]) -> np.ndarray:
    """Order each row's eigenvalues so that column k follows one branch by continuity.

    Row k+1 is paired with a prediction from the rows before it (the previous row, or the
    linear extrapolation of the last two) by the assignment of least total relative
    distance |λ_pred − λ| / (|λ_pred| + |λ|) (:func:`scipy.optimize.linear_sum_assignment`).
    The first row is sorted by |λ|, then by Im λ.

    Returns
    -------
    ndarray, complex, (n_rows, n)
    """
    rows = [np.asarray(r, dtype=complex).ravel() for r in eigenvalue_rows]
    if not rows or any(r.size != rows[0].size for r in rows):
        raise ArgumentError("eigenvalue_rows", len(rows), "rows of equal length")
    out = np.empty((len(rows), rows[0].size), dtype=complex)
    out[0] = rows[0][np.lexsort((-rows[0].imag, np.abs(rows[0])))]
    for k in range(1, len(rows)):
        pred = out[k - 1] if k == 1 else 2.0 * out[k - 1] - out[k - 2]
        cur = rows[k]
        scale = np.abs(pred)[:, None] + np.abs(cur)[None, :] + np.finfo(float).tiny
        i, j = scipy.optimize.linear_sum_assignment(np.abs(pred[:, None] - cur[None, :]) / scale)
        out[k, i] = cur[j]
    return out


@dataclass(frozen=True)
class Sweep:
    """Eigenvalues of one model at increasing speeds, tracked per branch.

    Attributes
    ----------
    model : str
        "modal" or "mujoco".
    speeds_m_s : ndarray (n_speeds,)
    eigenvalues : ndarray complex (n_speeds, n_states)
        Column k is one branch followed by continuity (:func:`track_branches`).
    flutter_indicator, divergence_indicator : ndarray (n_speeds,)
        The indicators at each speed (positive: unstable).
    labels : list of str
        Per branch: the structural mode it starts from at the first speed ("torsion 1",
        "bending 2", ...; conjugates end in "*"), else "real k" / "aero k" (a real root).
    tip_displacement_m : ndarray (n_speeds,) or None
        Equilibrium tip displacement at each speed (preloaded MuJoCo wing only).
    method : str
        "eig" or "pk".
    no_equilibrium_from_m_s : float or None
        Preloaded MuJoCo wing: the first speed without a static equilibrium (the sweep ends
        before it), else None.
    """

    model: str
    speeds_m_s: np.ndarray
    eigenvalues: np.ndarray
    flutter_indicator: np.ndarray
    divergence_indicator: np.ndarray
    labels: list[str] = field(default_factory=list)
    tip_displacement_m: np.ndarray | None = None
    method: str = "eig"
    no_equilibrium_from_m_s: float | None = None

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = −Re λ / |λ| of every branch (the V-g diagram's g is about 2ζ)."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), np.finfo(float).tiny)

    @property
    def omega_rad_s(self) -> np.ndarray:
        """Im λ (damped frequency, rad/s) of every branch."""
        return self.eigenvalues.imag

    def lowest_branches(self, count: int) -> np.ndarray:
        """Indices of the ``count`` oscillatory branches (Im λ > 0) lowest at the first speed."""
        first = self.eigenvalues[0]
        idx = np.flatnonzero(_is_oscillatory(first) & (first.imag > 0))
        return idx[np.argsort(first.imag[idx])][:count]

    def unstable_branches(self) -> np.ndarray:
        """Branches with Re λ > 0 somewhere, one per conjugate pair (Im λ >= 0 where Re λ
        is largest): the flutter branch and the diverging real root."""
        lam = self.eigenvalues
        peak = lam[np.argmax(lam.real, axis=0), np.arange(lam.shape[1])]
        return np.flatnonzero((peak.real > 0.0) & (peak.imag >= 0.0))

    def upper_branches(self) -> np.ndarray:
        """Branches with Im λ >= 0 at the first speed (one of each conjugate pair)."""
        return np.flatnonzero(self.eigenvalues[0].imag >= 0.0)

    def to_json(self) -> dict:
        """The whole sweep: speeds, and per branch (one of each conjugate pair) its label,
        eigenvalue (re, im), ζ, ω = Im λ and kind ("oscillatory" / "real") at each speed."""
        out: dict = {"method": self.method, "speeds_m_s": self.speeds_m_s.tolist()}
        if self.no_equilibrium_from_m_s is not None:
            out["no_equilibrium_from_m_s"] = self.no_equilibrium_from_m_s
        if self.tip_displacement_m is not None:
            out["tip_displacement_m"] = self.tip_displacement_m.tolist()
        branches = []
        for k in self.upper_branches():
            lam = self.eigenvalues[:, k]
            branches.append(
                {
                    "label": self.labels[k] if self.labels else f"branch {k}",
                    "eigenvalue_re": lam.real.tolist(),
                    "eigenvalue_im": lam.imag.tolist(),
                    "zeta": self.damping_ratio[:, k].tolist(),
                    "omega_rad_s": lam.imag.tolist(),
                    "kind": ["oscillatory" if o else "real" for o in _is_oscillatory(lam).tolist()],
                }
            )
        out["branches"] = branches
        return out


def branch_labels(system: _System, first_row: np.ndarray) -> list[str]:
    """Name each branch after the structural mode nearest to it at the first speed.

    Oscillatory eigenvalues with Im λ > 0 are paired with the undamped structural modes by
    the assignment of least total |log(|λ| / ω)| (:func:`scipy.optimize.linear_sum_assignment`);
    a mode is "<kind> <rank>" (rank among the modes of its kind); conjugates get "*"; real
    roots are "real k".
    """
    omega, kinds = system.structural_modes()
    rank: dict[str, int] = {}
    names = []
    for kind in kinds:
        rank[kind] = rank.get(kind, 0) + 1
        names.append(f"{kind} {rank[kind]}")
    lam = np.asarray(first_row)
    labels = [""] * lam.size
    upper = np.flatnonzero(_is_oscillatory(lam) & (lam.imag > 0))
    if upper.size and omega.size:
        cost = np.abs(
            np.log(np.abs(lam[upper])[:, None] / np.maximum(omega[None, :], np.finfo(float).tiny))
        )
        i, j = scipy.optimize.linear_sum_assignment(cost)
        for a, b in zip(i, j, strict=True):
            labels[upper[a]] = names[b]
    n_real = 0
    for k in range(lam.size):
        if labels[k]:
            continue
        if _is_oscillatory(lam[k : k + 1])[0]:
            if lam[k].imag > 0:
                labels[k] = f"oscillatory {k}"
            else:  # the conjugate partner of an upper branch
                partner = np.argmin(np.abs(lam - np.conj(lam[k])))
                labels[k] = (labels[partner] or f"oscillatory {partner}") + "*"
        else:
            n_real += 1
            labels[k] = f"real {n_real}"
    return labels


def check_speeds(speeds_m_s: Sequence[float] | np.ndarray) -> np.ndarray:
    """Validate a sweep: a 1-D increasing array of >= 2 finite speeds >= 0 (m/s)."""
    v = np.asarray(speeds_m_s, dtype=float)
    if v.ndim != 1 or v.size < 2 or not np.all(np.isfinite(v)) or v[0] < 0.0:
        raise ArgumentError("speeds", speeds_m_s, ">= 2 finite speeds >= 0, m/s")
    if np.any(np.diff(v) <= 0.0):
        raise ArgumentError("speeds", speeds_m_s, "strictly increasing speeds")
    return v


def default_speeds(wing: WingConfig, points: int = DEFAULT_SWEEP_POINTS) -> np.ndarray:
    """``points`` speeds from 0.1 V to 4 V, V the wing file's ``[aero] speed_m_s``."""
    speed = _aero_of(wing).speed_m_s
    if speed <= 0.0:
        raise ConfigError(wing.source, "aero.speed_m_s", speed, "> 0 (or give the speeds)")
    lo, hi = DEFAULT_SWEEP_FRACTIONS
    return np.linspace(lo * speed, hi * speed, points)


def _system_of(wing_or_system: WingConfig | _System, model: str, **options) -> _System:
    if isinstance(wing_or_system, _System):
        return wing_or_system
    return make_system(wing_or_system, model, **options)


def sweep(
    wing: WingConfig | _System,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    **options,
) -> Sweep:
    """Eigenvalues at each speed (default :func:`default_speeds`), tracked per branch.

    ``wing`` may be a :class:`WingConfig` (a system is made with ``model`` and ``options``,
    see :func:`make_system`) or an existing system. A preloaded MuJoCo wing that has no
    static equilibrium from some speed on (it diverged statically) ends the sweep there
    (``Sweep.no_equilibrium_from_m_s``); at least two speeds must remain.
    """
    system = _system_of(wing, model, **options)
    v = default_speeds(system.wing) if speeds_m_s is None else check_speeds(speeds_m_s)
    rows = []
    lost = None
    for speed in v:
        try:
            rows.append(system.eigenvalues(speed))
        except AvcMjError:
            if not getattr(system, "preload", Preload()).active or len(rows) < 2:
                raise
            lost = float(speed)
            break
    v = v[: len(rows)]
    tracked = track_branches(rows)
    tips = [system.tip_displacement_m(s) for s in v]
    return Sweep(
        model=system.name,
        speeds_m_s=v,
        eigenvalues=tracked,
        flutter_indicator=np.array([flutter_indicator(r) for r in rows]),
        divergence_indicator=np.array([system.divergence_indicator(s) for s in v]),
        labels=branch_labels(system, tracked[0]),
        tip_displacement_m=None if tips[0] is None else np.array(tips, dtype=float),
        method=system.method,
        no_equilibrium_from_m_s=lost,
    )


# ---------------------------------------------------------------------------------------
# critical speeds
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Crossing:
    """A critical speed: the first sign change of an indicator along the sweep.

    Attributes
    ----------
    kind : str
        "divergence" or "flutter".
    speed_m_s : float
        Bisected critical speed; the sign change lies within ``resolution_m_s`` of it. When
        ``below_first_speed``: the first speed of the sweep (an upper bound).
    omega_rad_s : float
        Im λ of the critical eigenvalue there (0 for divergence).
    eigenvalue : complex
        The critical eigenvalue at ``speed_m_s``.
    resolution_m_s : float
        Bisection tolerance.
    reduced_frequency : float
        k = ω b / V, b the span-averaged semichord.
    below_first_speed : bool
        The model is already unstable at the sweep's first speed: the crossing lies below it.
    tip_displacement_m : float or None
        Equilibrium tip displacement there (preloaded MuJoCo wing), else None.
    """

    kind: str
    speed_m_s: float
    omega_rad_s: float
    eigenvalue: complex
    resolution_m_s: float
    reduced_frequency: float = 0.0
    below_first_speed: bool = False
    tip_displacement_m: float | None = None


def find_crossing(
    system: _System,
    result: Sweep,
    kind: str,
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
) -> Crossing | None:
    """Refine the first unstable bracket of ``result`` by bisection; None if none.

    A sweep already unstable at its first speed gives a crossing with
    ``below_first_speed = True`` at that speed (no bisection).
    """
    if kind not in ("divergence", "flutter"):
        raise ArgumentError("kind", kind, "'divergence' or 'flutter'")
    if not (resolution_m_s > 0.0 and math.isfinite(resolution_m_s)):
        raise ArgumentError("resolution_m_s", resolution_m_s, "a positive speed, m/s")
    flutter = kind == "flutter"
    values = result.flutter_indicator if flutter else result.divergence_indicator
    unstable = np.flatnonzero(values > 0.0)
    if unstable.size == 0:
        return None
    i = int(unstable[0])
    v = result.speeds_m_s
    f = system.flutter_indicator if flutter else system.divergence_indicator
    if i == 0:
        speed = float(v[0])
        lam = _critical(system.eigenvalues(speed), oscillatory=flutter)
    else:
        speed = float(scipy.optimize.bisect(f, v[i - 1], v[i], xtol=resolution_m_s))
        # the critical eigenvalue is the one that is unstable just above: near the crossing
        # the flutter root's Re λ is ~0 and a neutral mode could win the argmax at `speed`
        above = min(speed + resolution_m_s, float(v[i]))
        if f(above) <= 0.0:
            above = float(v[i])
        marker = _critical(system.eigenvalues(above), oscillatory=flutter)
        here = np.asarray(system.eigenvalues(speed))
        lam = None if marker is None else complex(here[np.argmin(np.abs(here - marker))])
    lam = complex(0.0) if lam is None else lam
    omega = abs(lam.imag) if flutter else 0.0
    k = omega * system.reference_semichord_m / speed if speed > 0.0 else math.inf
    return Crossing(
        kind,
        speed,
        omega,
        lam,
        resolution_m_s,
        reduced_frequency=k,
        below_first_speed=i == 0,
        tip_displacement_m=system.tip_displacement_m(speed),
    )


@dataclass(frozen=True)
class StabilityResult:
    """A sweep and the divergence and flutter crossings found in it."""

    sweep: Sweep
    divergence: Crossing | None
    flutter: Crossing | None
    theory: str = "quasi_steady"
    rho_kg_m3: float | None = None

    def summary(self) -> dict[str, float | bool | None]:
        """The JSON record of the critical points (None: not found in the range).

        ``flutter_speed_m_s`` is None also when the sweep is unstable from its first speed;
        then ``flutter_below_first_speed`` is True (likewise for divergence).
        """
        out: dict[str, float | bool | None] = {}
        for c, name in ((self.divergence, "divergence"), (self.flutter, "flutter")):
            found = c is not None and not c.below_first_speed
            out[f"{name}_speed_m_s"] = c.speed_m_s if found else None
            out[f"{name}_below_first_speed"] = bool(c is not None and c.below_first_speed)
        f = (
            self.flutter
            if self.flutter is not None and not self.flutter.below_first_speed
            else None
        )
        out["flutter_omega_rad_s"] = None if f is None else f.omega_rad_s
        out["flutter_reduced_frequency"] = None if f is None else f.reduced_frequency
        out["tip_displacement_m"] = None if f is None else f.tip_displacement_m
        return out

    def warnings(self) -> list[str]:
        """A quasi-steady flutter point at k > :data:`QUASI_STEADY_K_LIMIT`; instability
        from the first speed."""
        out = []
        f = self.flutter
        if f is not None and f.below_first_speed:
            out.append(
                f"{self.sweep.model}: unstable (flutter) from the first speed "
                f"{f.speed_m_s:g} m/s: the flutter speed lies below the sweep"
            )
        if self.sweep.no_equilibrium_from_m_s is not None:
            out.append(
                f"{self.sweep.model}: no static equilibrium from "
                f"{self.sweep.no_equilibrium_from_m_s:g} m/s on (static divergence of the "
                f"loaded wing); the sweep ends at {self.sweep.speeds_m_s[-1]:g} m/s"
            )
        d = self.divergence
        if d is not None and d.below_first_speed:
            out.append(
                f"{self.sweep.model}: a real root is unstable from the first speed "
                f"{d.speed_m_s:g} m/s: divergence below the sweep"
            )
        if (
            f is not None
            and not f.below_first_speed
            and self.theory == "quasi_steady"
            and f.reduced_frequency > QUASI_STEADY_K_LIMIT
        ):
            out.append(
                f"{self.sweep.model}: quasi-steady flutter point at k = {f.reduced_frequency:.3g}"
                f" > {QUASI_STEADY_K_LIMIT:g}: outside the quasi-steady model's range "
                "(use --theory unsteady or --method pk)"
            )
        return out

    def to_json(self) -> dict:
        """Summary, warnings, theory, density and the whole sweep (:meth:`Sweep.to_json`)."""
        return {
            **self.summary(),
            "theory": self.theory,
            "rho_kg_m3": self.rho_kg_m3,
            "warnings": self.warnings(),
            "sweep": self.sweep.to_json(),
        }


def analyze(
    wing: WingConfig | _System,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options,
) -> StabilityResult:
    """Sweep, then bisect both the divergence and the flutter speed (see :func:`sweep`)."""
    system = _system_of(wing, model, **options)
    result = sweep(system, speeds_m_s)
    return StabilityResult(
        result,
        find_crossing(system, result, "divergence", resolution_m_s),
        find_crossing(system, result, "flutter", resolution_m_s),
        theory=system.params.theory,
        rho_kg_m3=system.params.rho_kg_m3,
    )


def divergence_speed(
    wing: WingConfig | _System,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options,
) -> Crossing | None:
    """Static divergence speed in the sweep's range (None if none), see the module doc."""
    system = _system_of(wing, model, **options)
    return find_crossing(system, sweep(system, speeds_m_s), "divergence", resolution_m_s)


def flutter_speed(
    wing: WingConfig | _System,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options,
) -> Crossing | None:
    """First flutter speed in the sweep's range and its frequency (None if none)."""
    system = _system_of(wing, model, **options)
    return find_crossing(system, sweep(system, speeds_m_s), "flutter", resolution_m_s)


# ---------------------------------------------------------------------------------------
# plot and command line: avc_mj.analysis.stability_plot, avc_mj.cli.stability
# ---------------------------------------------------------------------------------------


def plot_stability(*args, **kwargs):
    """See :func:`avc_mj.analysis.stability_plot.plot_stability`."""
    from avc_mj.analysis.stability_plot import plot_stability as plot

    return plot(*args, **kwargs)


def parse_speeds(text: str) -> np.ndarray:
    """``"A:B:STEP"`` → speeds A, A + STEP, ... up to B (inclusive within STEP/1000), m/s."""
    allowed = "A:B:STEP in m/s with 0 <= A < B, STEP > 0 and at most 10000 points"
    try:
        a, b, step = (float(x) for x in text.split(":"))
    except ValueError:
        raise ArgumentError("--speeds", text, allowed) from None
    if not (all(map(math.isfinite, (a, b, step))) and 0.0 <= a < b and step > 0.0):
        raise ArgumentError("--speeds", text, allowed)
    n = math.floor((b - a) / step + 1e-3) + 1
    if not 2 <= n <= 10000:
        raise ArgumentError("--speeds", text, allowed + " (and >= 2 points)")
    return a + step * np.arange(n)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``avc-mj stability`` (defined in :mod:`avc_mj.cli.stability`)."""
    from avc_mj.cli.stability import add_arguments as add

    add(parser)


def run_cli(args: argparse.Namespace) -> int:
    """Run ``avc-mj stability`` (:func:`avc_mj.cli.stability.run_cli`)."""
    from avc_mj.cli.stability import run_cli as run

    return run(args)
