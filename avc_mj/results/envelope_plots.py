"""Plots of a campaign's loads envelope: the tuning curve against H and the correlated
loads (root moment against root torque). They draw what :mod:`avc_mj.analysis.envelope`
computed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from avc_mj.analysis.envelope import QUANTITIES, tuning_curve


def plot_tuning_curves(
    rows: list[dict[str, Any]], path: str | Path, source: str = "metrics"
) -> Path | None:
    """Peak and minimum of every quantity against the gust gradient H (ft), one colour per
    group of the other inputs. Returns the file, or None when no case has H."""
    import matplotlib.pyplot as plt

    qs = [q for q in QUANTITIES if tuning_curve(rows, q, source)]
    if not qs:
        return None
    fig, axes = plt.subplots(len(qs), 1, figsize=(8, 2.4 * len(qs)), sharex=True, squeeze=False)
    for ax, q in zip(axes[:, 0], qs, strict=True):
        curves = tuning_curve(rows, q, source)
        for k, (label, c) in enumerate(sorted(curves.items())):
            col = f"C{k % 10}"
            ax.plot(
                c["axis"], c["max"], ".", ms=3, color=col, label=label if len(curves) < 13 else None
            )
            ax.plot(c["axis"], c["min"], ".", ms=3, color=col, alpha=0.4)
        ax.set_ylabel(f"{q}\n[{QUANTITIES[q]}]", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("gust gradient H [ft]")
    axes[0, 0].set_title(f"1-cos tuning curve ({'MuJoCo' if source == 'metrics' else 'linear'})")
    if len(tuning_curve(rows, qs[0], source)) < 13:
        axes[0, 0].legend(fontsize=6, loc="best")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_correlated_loads(
    rows: list[dict[str, Any]], path: str | Path, source: str = "metrics"
) -> Path | None:
    """Root moment against root torque at each case's moment and torque extremes, with the
    convex hull of all those points (the correlated-loads envelope)."""
    import matplotlib.pyplot as plt
    from scipy.spatial import ConvexHull, QhullError

    pts = []
    for r in rows:
        m = r.get(source, {})
        if source == "metrics" and r["status"] != "completed":
            continue
        try:
            pts += [
                (m["root_bending_nm_max"], m["root_torque_at_moment_max_nm"]),
                (m["root_bending_nm_min"], m["root_torque_at_moment_min_nm"]),
                (m["root_bending_at_torque_max_nm"], m["root_torque_nm_max"]),
                (m["root_bending_at_torque_min_nm"], m["root_torque_nm_min"]),
            ]
        except KeyError:
            continue
    if not pts:
        return None
    p = np.array(pts, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(p[:, 0], p[:, 1], ".", ms=3, alpha=0.5)
    try:
        hull = ConvexHull(p)
        loop = np.append(hull.vertices, hull.vertices[0])
        ax.plot(p[loop, 0], p[loop, 1], "k-", lw=1, label="envelope (convex hull)")
        ax.legend(fontsize=8)
    except (QhullError, ValueError):
        pass
    ax.set_xlabel("root bending moment [N m]")
    ax.set_ylabel("root torque [N m]")
    ax.set_title("Correlated loads")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
