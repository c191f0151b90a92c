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

An indicator per instability is positive when unstable: flutter, the largest real part of
an oscillatory eigenvalue; divergence, ``-det(I + K⁻¹ K_aero)`` for the modal model and the
largest real eigenvalue of A for MuJoCo. The first sign change along the sweep brackets the
critical speed, which :func:`scipy.optimize.bisect` then refines to ``resolution_m_s``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.optimize

from avc_mj.config.aero import AeroParams
from avc_mj.config.wing import WingConfig, load_wing
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.modal.aero import aeroelastic_state_space, modal_aero
from avc_mj.modal.model import ModalModel

MODELS = ("modal", "mujoco")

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
#: Indicator value when no eigenvalue of the kind exists (only its sign is ever used).
_NO_EIGENVALUE = -1.0


# ---------------------------------------------------------------------------------------
# the two eigenvalue systems
# ---------------------------------------------------------------------------------------


def _aero_of(wing: WingConfig) -> AeroParams:
    if wing.aero is None:
        raise ConfigError(wing.source, "aero", None, "an [aero] table (air density, lift slope)")
    return replace(
        wing.aero,
        root_incidence_rad=0.0,
        zero_lift_angle_rad=0.0,
        cl0=0.0,
        cm0_ac=0.0,
        aileron=None,
    )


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
    return complex(sel[np.argmax(sel.real)]) if sel.size else None


def flutter_indicator(eigenvalues: np.ndarray) -> float:
    """Largest real part of an oscillatory eigenvalue, 1/s (positive: flutter)."""
    lam = _critical(np.asarray(eigenvalues, dtype=complex), oscillatory=True)
    return _NO_EIGENVALUE if lam is None else lam.real


def real_root_indicator(eigenvalues: np.ndarray) -> float:
    """Largest real eigenvalue, 1/s (positive: static divergence)."""
    lam = _critical(np.asarray(eigenvalues, dtype=complex), oscillatory=False)
    return _NO_EIGENVALUE if lam is None else lam.real


class _System:
    """Eigenvalues of one model against speed, memoised per speed."""

    name = ""

    def __init__(self, wing: WingConfig) -> None:
        self.wing = wing
        self.params = _aero_of(wing)
        self._memo: dict[float, np.ndarray] = {}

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
    """The modal model (:class:`~avc_mj.modal.model.ModalModel`) with strip-theory matrices."""

    name = "modal"

    def __init__(
        self,
        wing: WingConfig,
        n_bending: int = DEFAULT_BENDING_MODES,
        n_torsion: int = DEFAULT_TORSION_MODES,
    ) -> None:
        super().__init__(wing)
        _positive_int("n_bending", n_bending)
        _positive_int("n_torsion", n_torsion)
        self.model = ModalModel(wing, n_bending, n_torsion)

    def _state_matrix(self, speed_m_s: float) -> np.ndarray:
        return aeroelastic_state_space(self.model, self.params_at(speed_m_s)).A

    def divergence_indicator(self, speed_m_s: float) -> float:
        """``-det(I + K⁻¹ K_aero)``: −1 at V = 0, positive once K + K_aero is singular."""
        k = self.model.K
        k_aero = modal_aero(self.model, self.params_at(speed_m_s)).k_aero
        return -float(np.linalg.det(np.linalg.solve(k, k + k_aero)))


class MujocoSystem(_System):
    """The MuJoCo wing, built once, linearised with the aerodynamic callback installed."""

    name = "mujoco"

    def __init__(self, wing: WingConfig, segments: int | None = None) -> None:
        from avc_mj.mj.build import build_wing

        super().__init__(wing)
        _positive_int("segments", segments, allow_none=True)
        self.wm = build_wing(wing, segments)  # compiled before any callback is installed
        if self.params.unsteady:
            from avc_mj.mj.unsteady import add_lag_states

            self.wm = add_lag_states(self.wm, self.params)

    def _state_matrix(self, speed_m_s: float) -> np.ndarray:
        from avc_mj.mj.aero_callback import installed, make_callback
        from avc_mj.mj.linearize import linearize

        callback = make_callback(self.wm, self.params_at(speed_m_s))
        with installed(callback):
            return linearize(self.wm).A


def make_system(
    wing: WingConfig,
    model: str = "modal",
    *,
    n_bending: int = DEFAULT_BENDING_MODES,
    n_torsion: int = DEFAULT_TORSION_MODES,
    segments: int | None = None,
) -> ModalSystem | MujocoSystem:
    """The eigenvalue system of ``model`` ("modal" or "mujoco") for ``wing``."""
    if model == "modal":
        return ModalSystem(wing, n_bending, n_torsion)
    if model == "mujoco":
        return MujocoSystem(wing, segments)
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
    """

    model: str
    speeds_m_s: np.ndarray
    eigenvalues: np.ndarray
    flutter_indicator: np.ndarray
    divergence_indicator: np.ndarray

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


def _system_of(
    wing_or_system: WingConfig | ModalSystem | MujocoSystem, model: str, **options: int | None
) -> ModalSystem | MujocoSystem:
    if isinstance(wing_or_system, _System):
        return wing_or_system
    return make_system(wing_or_system, model, **options)


def sweep(
    wing: WingConfig | ModalSystem | MujocoSystem,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    **options: int | None,
) -> Sweep:
    """Eigenvalues at each speed (default :func:`default_speeds`), tracked per branch.

    ``wing`` may be a :class:`WingConfig` (a system is made with ``model`` and ``options``:
    ``n_bending``, ``n_torsion``, ``segments``) or an existing system.
    """
    system = _system_of(wing, model, **options)
    v = default_speeds(system.wing) if speeds_m_s is None else check_speeds(speeds_m_s)
    rows = [system.eigenvalues(s) for s in v]
    return Sweep(
        model=system.name,
        speeds_m_s=v,
        eigenvalues=track_branches(rows),
        flutter_indicator=np.array([flutter_indicator(r) for r in rows]),
        divergence_indicator=np.array([system.divergence_indicator(s) for s in v]),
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
        Bisected critical speed; the sign change lies within ``resolution_m_s`` of it.
    omega_rad_s : float
        Im λ of the critical eigenvalue there (0 for divergence).
    eigenvalue : complex
        The critical eigenvalue at ``speed_m_s``.
    resolution_m_s : float
        Bisection tolerance.
    """

    kind: str
    speed_m_s: float
    omega_rad_s: float
    eigenvalue: complex
    resolution_m_s: float


def find_crossing(
    system: ModalSystem | MujocoSystem,
    result: Sweep,
    kind: str,
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
) -> Crossing | None:
    """Refine the first unstable bracket of ``result`` by bisection; None if none."""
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
    if i == 0:
        raise ArgumentError(
            "speeds",
            float(v[0]),
            f"a sweep starting below the {kind} speed (the {system.name} model is already "
            f"unstable at {v[0]:g} m/s)",
        )
    f = system.flutter_indicator if flutter else system.divergence_indicator
    speed = float(scipy.optimize.bisect(f, v[i - 1], v[i], xtol=resolution_m_s))
    lam = _critical(system.eigenvalues(speed), oscillatory=flutter)
    lam = complex(0.0) if lam is None else lam
    return Crossing(kind, speed, abs(lam.imag) if flutter else 0.0, lam, resolution_m_s)


@dataclass(frozen=True)
class StabilityResult:
    """A sweep and the divergence and flutter crossings found in it."""

    sweep: Sweep
    divergence: Crossing | None
    flutter: Crossing | None

    def summary(self) -> dict[str, float | None]:
        """The JSON record: divergence and flutter speed (m/s), flutter frequency (rad/s)."""
        return {
            "divergence_speed_m_s": None if self.divergence is None else self.divergence.speed_m_s,
            "flutter_speed_m_s": None if self.flutter is None else self.flutter.speed_m_s,
            "flutter_omega_rad_s": None if self.flutter is None else self.flutter.omega_rad_s,
        }


def analyze(
    wing: WingConfig | ModalSystem | MujocoSystem,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options: int | None,
) -> StabilityResult:
    """Sweep, then bisect both the divergence and the flutter speed (see :func:`sweep`)."""
    system = _system_of(wing, model, **options)
    result = sweep(system, speeds_m_s)
    return StabilityResult(
        result,
        find_crossing(system, result, "divergence", resolution_m_s),
        find_crossing(system, result, "flutter", resolution_m_s),
    )


def divergence_speed(
    wing: WingConfig | ModalSystem | MujocoSystem,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options: int | None,
) -> Crossing | None:
    """Static divergence speed in the sweep's range (None if none), see the module doc."""
    system = _system_of(wing, model, **options)
    return find_crossing(system, sweep(system, speeds_m_s), "divergence", resolution_m_s)


def flutter_speed(
    wing: WingConfig | ModalSystem | MujocoSystem,
    speeds_m_s: Sequence[float] | np.ndarray | None = None,
    model: str = "modal",
    resolution_m_s: float = DEFAULT_RESOLUTION_M_S,
    **options: int | None,
) -> Crossing | None:
    """First flutter speed in the sweep's range and its frequency (None if none)."""
    system = _system_of(wing, model, **options)
    return find_crossing(system, sweep(system, speeds_m_s), "flutter", resolution_m_s)


# ---------------------------------------------------------------------------------------
# plot
# ---------------------------------------------------------------------------------------


def plot_stability(
    path_png: str | os.PathLike,
    results: dict[str, StabilityResult],
    title: str = "",
    branches: int = 6,
    size_px: tuple[int, int] = (1000, 900),
    dpi: float = 100.0,
) -> Path:
    """Damping ratio ζ and frequency Im λ against speed, models overlaid; PNG written atomically.

    ``results`` maps model name to result; each model shows its ``branches`` lowest
    oscillatory branches (at the first speed) and every unstable branch, modal solid, MuJoCo
    dashed, with the flutter and divergence speeds as vertical lines. A real root has
    ζ = ±1 (−1 once it is positive: divergence).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from avc_mj.core.files import atomic_open

    if not results:
        raise ArgumentError("results", results, "at least one model's result")
    fig = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    ax_z, ax_w = fig.subplots(2, 1, sharex=True)
    styles = {"modal": "-", "mujoco": "--"}
    for m, (name, res) in enumerate(results.items()):
        sw = res.sweep
        ls = styles.get(name, ":")
        shown = list(sw.lowest_branches(branches))
        shown += [k for k in sw.unstable_branches() if k not in shown]
        for rank, k in enumerate(shown):
            label = f"{name} branch {rank + 1}"
            color = f"C{rank % 10}"
            ax_z.plot(sw.speeds_m_s, sw.damping_ratio[:, k], ls, color=color, label=label)
            ax_w.plot(sw.speeds_m_s, sw.omega_rad_s[:, k], ls, color=color)
        for crossing in (res.flutter, res.divergence):
            if crossing is None:
                continue
            for ax in (ax_z, ax_w):
                ax.axvline(crossing.speed_m_s, color="k", ls=ls, lw=0.8)
            ax_w.annotate(
                f"{crossing.kind} ({name}) {crossing.speed_m_s:.4g} m/s",
                (crossing.speed_m_s, 0.97),
                xycoords=ax_w.get_xaxis_transform(),
                rotation=90,
                va="top",
                ha="right" if m % 2 == 0 else "left",  # first model left of its line
                fontsize="small",
            )
    ax_z.axhline(0.0, color="k", lw=0.5)
    ax_z.set_ylabel("damping ratio ζ = −Re λ/|λ|  (g = 2ζ)")
    ax_w.set_ylabel("frequency Im λ [rad/s]")
    ax_w.set_xlabel("flight speed V [m/s]")
    ax_z.set_title(title or "aeroelastic eigenvalues (quasi-steady strip theory)")
    for ax in (ax_z, ax_w):
        ax.grid(True, alpha=0.3)
    ax_z.legend(loc="best", fontsize="x-small", ncol=2)
    fig.tight_layout()
    with atomic_open(path_png, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return Path(path_png)


# ---------------------------------------------------------------------------------------
# command line (wired by avc_mj.cli.main as `avc-mj stability`)
# ---------------------------------------------------------------------------------------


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
    """Arguments of ``avc-mj stability``."""
    parser.add_argument("wing", help="wing TOML file with an [aero] table")
    parser.add_argument(
        "--speeds", default=None, metavar="A:B:STEP", help="speed sweep, m/s (default 0.1 V..4 V)"
    )
    parser.add_argument("--model", choices=(*MODELS, "both"), default="both")
    parser.add_argument("--json", action="store_true", help="print the critical speeds as JSON")
    parser.add_argument("--plot", default=None, metavar="FILE.png", help="write a V-g/V-ω plot")
    parser.add_argument("--bending-modes", type=int, default=DEFAULT_BENDING_MODES)
    parser.add_argument("--torsion-modes", type=int, default=DEFAULT_TORSION_MODES)
    parser.add_argument("--segments", type=int, default=None, help="MuJoCo segments (file's)")
    parser.add_argument(
        "--resolution", type=float, default=DEFAULT_RESOLUTION_M_S, help="bisection tolerance, m/s"
    )


def _table(wing: WingConfig, name: str, res: StabilityResult, columns: int = 4) -> str:
    sw = res.sweep
    ks = sw.lowest_branches(columns)
    head = f"{'V m/s':>9}" + "".join(
        f"  {f'w{r + 1} rad/s':>10} {f'zeta{r + 1}':>8}" for r in range(len(ks))
    )
    lines = [f"wing: {wing.name}   model: {name}", head]
    for i, v in enumerate(sw.speeds_m_s):
        cells = "".join(
            f"  {sw.omega_rad_s[i, k]:>10.4g} {sw.damping_ratio[i, k]:>8.4f}" for k in ks
        )
        lines.append(f"{v:>9.4g}{cells}")
    s = res.summary()
    div, flu, om = s["divergence_speed_m_s"], s["flutter_speed_m_s"], s["flutter_omega_rad_s"]
    lines.append(f"divergence: {'none in range' if div is None else f'{div:.4f} m/s'}")
    lines.append(
        "flutter:    " + ("none in range" if flu is None else f"{flu:.4f} m/s at {om:.4f} rad/s")
    )
    return "\n".join(lines)


def run_cli(args: argparse.Namespace) -> int:
    """Run ``avc-mj stability`` (see :func:`add_arguments`); returns the exit status."""
    wing = load_wing(args.wing)
    speeds = parse_speeds(args.speeds) if args.speeds else default_speeds(wing)
    names = MODELS if args.model == "both" else (args.model,)
    options = {
        "modal": {"n_bending": args.bending_modes, "n_torsion": args.torsion_modes},
        "mujoco": {"segments": args.segments},
    }
    results = {
        name: analyze(wing, speeds, name, args.resolution, **options[name]) for name in names
    }
    if args.plot:
        plot_stability(args.plot, results, title=f"{wing.name}: aeroelastic eigenvalues")
    if args.json:
        print(json.dumps({name: res.summary() for name, res in results.items()}, indent=2))
    elif args.plot:
        for name, res in results.items():
            print(f"{name}: {json.dumps(res.summary())}")
        print(f"plot: {args.plot}")
    else:
        print("\n\n".join(_table(wing, name, res) for name, res in results.items()))
    return 0
