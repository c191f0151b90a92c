"""The V-g / V-ω plot of :mod:`avc_mj.analysis.stability` results (matplotlib, Agg)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from avc_mj.core.errors import ArgumentError


def plot_stability(
    path_png: str | os.PathLike,
    results: dict,
    title: str = "",
    branches: int = 6,
    size_px: tuple[int, int] = (1000, 900),
    dpi: float = 100.0,
) -> Path:
    """Damping ratio ζ and frequency Im λ against speed, models overlaid; PNG written atomically.

    ``results`` maps a model name to its :class:`~avc_mj.analysis.stability.StabilityResult`.
    Each model shows its ``branches`` lowest oscillatory branches (at the first speed) and
    every unstable branch, one of each conjugate pair (positive frequencies only), labelled
    by the structural mode they start from ("torsion 1", ...); modal solid, MuJoCo dashed,
    p-k dotted. Critical speeds are vertical lines named in the legend (readable at any
    density of lines). A real root has ζ = ±1 (−1 once it is positive: divergence).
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
    colors: dict[str, str] = {}
    theories = set()
    for name, res in results.items():
        sw = res.sweep
        theories.add(res.theory)
        ls = ":" if sw.method == "pk" else styles.get(name, "-.")
        shown = list(sw.lowest_branches(branches))
        shown += [k for k in sw.unstable_branches() if k not in shown]
        for k in shown:
            label = sw.labels[k].rstrip("*") if sw.labels else f"branch {k}"
            color = colors.setdefault(label, f"C{len(colors) % 10}")
            tag = f"{name}{' p-k' if sw.method == 'pk' else ''}: {label}"
            omega = np.where(sw.omega_rad_s[:, k] >= 0.0, sw.omega_rad_s[:, k], np.nan)
            ax_z.plot(sw.speeds_m_s, sw.damping_ratio[:, k], ls, color=color, label=tag)
            ax_w.plot(sw.speeds_m_s, omega, ls, color=color)
        for crossing in (res.flutter, res.divergence):
            if crossing is None or crossing.below_first_speed:
                continue
            tip = crossing.tip_displacement_m
            text = f"{crossing.kind} ({name}) {crossing.speed_m_s:.4g} m/s"
            if crossing.kind == "flutter":
                text += f", {crossing.omega_rad_s:.4g} rad/s, k = {crossing.reduced_frequency:.3g}"
            if tip is not None:
                text += f", tip {tip:.3g} m"
            lc = "k" if crossing.kind == "flutter" else "0.45"
            ax_z.axvline(crossing.speed_m_s, color=lc, ls=ls, lw=0.9, label=text)
            ax_w.axvline(crossing.speed_m_s, color=lc, ls=ls, lw=0.9)
    ax_z.axhline(0.0, color="k", lw=0.5)
    ax_w.set_ylim(bottom=0.0)
    ax_z.set_ylabel("damping ratio ζ = −Re λ/|λ|  (g ≈ 2ζ)")
    ax_w.set_ylabel("frequency Im λ [rad/s]")
    ax_w.set_xlabel("flight speed V [m/s]")
    theory = " / ".join(sorted(t.replace("_", "-") for t in theories))
    ax_z.set_title(title or f"aeroelastic eigenvalues ({theory} strip theory)")
    for ax in (ax_z, ax_w):
        ax.grid(True, alpha=0.3)
    ax_z.legend(loc="lower left", fontsize="x-small", ncol=2, framealpha=0.85)
    fig.tight_layout()
    with atomic_open(path_png, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return Path(path_png)
