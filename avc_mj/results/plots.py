"""Static PNG plots of recorded variants (matplotlib, Agg canvas, no pyplot state).

Figures are built with :class:`matplotlib.figure.Figure` on an explicit Agg canvas, so
nothing touches the global pyplot figure manager or the interactive backend, and each PNG
is written atomically through :func:`avc_mj.core.files.atomic_open`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from avc_mj.core.errors import ArgumentError
from avc_mj.core.files import atomic_open
from avc_mj.core.record import Record

#: Standard plot set: file name -> (signal, y label, title).
STANDARD_PLOTS = {
    "tip_deflection.png": ("tip_w_m", "tip deflection w [m]", "Tip deflection"),
    "tip_twist.png": ("tip_theta_rad", "tip twist theta [rad]", "Tip twist"),
    "voltages.png": ("voltage_v", "patch voltage [V]", "Patch voltages"),
    "root_bending_moment.png": ("root_bending_nm", "root bending moment [N m]", "Root bending"),
}


def _figure(size_px: tuple[int, int], dpi: float) -> Figure:
    width_px, height_px = size_px
    if min(width_px, height_px) < 1 or dpi <= 0:
        raise ArgumentError("size_px/dpi", (size_px, dpi), "positive pixel sizes and dpi")
    fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _save_png(fig: Figure, path_png: str | os.PathLike, dpi: float) -> Path:
    with atomic_open(path_png, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi)
    return Path(path_png)


def plot_time_series(
    path_png: str | os.PathLike,
    records: Sequence[Record],
    signal: str,
    ylabel: str,
    title: str,
    *,
    max_lines_per_variant: int = 8,
    size_px: tuple[int, int] = (1200, 600),
    dpi: float = 100.0,
) -> Path:
    """Overlay one signal of several variants against time and save a PNG.

    Parameters
    ----------
    path_png : str or os.PathLike
        Output file.
    records : sequence of Record
        Variants; those without ``signal`` are left out.
    signal : str
        Signal name. A signal of width k draws k lines per variant, or, when k exceeds
        ``max_lines_per_variant``, one line of the maximum absolute value per variant.
    ylabel, title : str
        Axis label and title.
    max_lines_per_variant : int
        Widest signal drawn line by line.
    size_px : (int, int)
        Image width and height [pixel].
    dpi : float
        Resolution used to convert ``size_px`` to inches.

    Returns
    -------
    pathlib.Path
        ``path_png``.
    """
    having = [r for r in records if signal in r.signal_widths]
    if not having:
        raise ArgumentError("signal", signal, "a signal recorded by at least one variant")
    fig = _figure(size_px, dpi)
    ax = fig.add_subplot()
    for rec in having:
        y = np.asarray(rec.signal(signal))
        t = rec.t_s
        if y.ndim == 1:
            ax.plot(t, y, label=rec.name)
        elif y.shape[1] <= max_lines_per_variant:
            for i in range(y.shape[1]):
                ax.plot(t, y[:, i], label=f"{rec.name} [{i}]")
        else:
            peak = np.max(np.abs(y), axis=1) if y.size else np.zeros(0)
            ax.plot(t, peak, label=f"{rec.name} max |.|")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return _save_png(fig, path_png, dpi)


def plot_standard_set(
    out_dir: str | os.PathLike,
    records: Sequence[Record],
    *,
    size_px: tuple[int, int] = (1200, 600),
    dpi: float = 100.0,
) -> list[Path]:
    """Write the standard plots (see :data:`STANDARD_PLOTS`) into ``out_dir``.

    A plot whose signal no variant recorded is skipped.

    Returns
    -------
    list of pathlib.Path
        The files written, in :data:`STANDARD_PLOTS` order.
    """
    out = Path(out_dir)
    if not out.is_dir():
        raise ArgumentError("out_dir", str(out), "an existing directory")
    written = []
    for file_name, (signal, ylabel, title) in STANDARD_PLOTS.items():
        if any(signal in r.signal_widths for r in records):
            written.append(
                plot_time_series(
                    out / file_name, records, signal, ylabel, title, size_px=size_px, dpi=dpi
                )
            )
    return written
