"""Figures of the aircraft study, laid out like thesis Figs 4.1-4.4 (tip bending, tip
twist, position vector R, Euler angles), every variant on the same axes, plus the root
loads. They draw what :mod:`avc_mj.mj.aircraft_sim` recorded."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from avc_mj.core.files import atomic_path  # noqa: E402

FIGURES = {
    "fig4_1_tip_bending.png": (
        "Tip bending (perturbation about trim)",
        [("tip_w_right_m", "right tip w", "m"), ("tip_w_left_m", "left tip w", "m")],
    ),
    "fig4_2_tip_twist.png": (
        "Tip twist (perturbation about trim)",
        [
            ("tip_theta_right_rad", "right tip θ", "rad"),
            ("tip_theta_left_rad", "left tip θ", "rad"),
        ],
    ),
    "fig4_3_position.png": (
        "Position vector R about the trimmed flight path",
        [("R_x_m", "R_x", "m"), ("R_y_m", "R_y", "m"), ("R_z_m", "R_z", "m")],
    ),
    "fig4_4_euler_angles.png": (
        "Euler angles (perturbation about trim)",
        [
            ("roll_rad", "roll φ", "rad"),
            ("pitch_rad", "pitch θ", "rad"),
            ("yaw_rad", "yaw ψ", "rad"),
        ],
    ),
    "root_loads.png": (
        "Root loads (right wing): clamp reaction, and host / patch parts at the root hinge",
        [
            ("root_M_right_nm", "clamp bending moment", "N·m"),
            ("root_M_host_right_nm", "hinge bending: host", "N·m"),
            ("root_M_patch_right_nm", "hinge bending: patches", "N·m"),
        ],
    ),
}


def write_figures(where: Path, records: list) -> list[Path]:  # noqa: ANN001 (FlightRecord)
    """Write :data:`FIGURES` for ``records`` into ``where``; returns the paths."""
    out = []
    for fname, (title, rows) in FIGURES.items():
        fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows)), sharex=True)
        axes = np.atleast_1d(axes)
        for ax, (key, label, unit) in zip(axes, rows, strict=True):
            for rec in records:
                s = rec.signals
                if key in s and len(s[key]):
                    ax.plot(s["t_s"], s[key], label=rec.name, lw=1.0)
            ax.set_ylabel(f"{label} ({unit})")
            ax.grid(True, alpha=0.3)
        axes[0].set_title(title)
        axes[0].legend(fontsize=8, loc="best")
        axes[-1].set_xlabel("t (s)")
        fig.tight_layout()
        path = Path(where) / fname
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=90, format="png")
        plt.close(fig)
        out.append(path)
    return out
