"""Rerun recording of a slewing run (rerun-sdk 0.41): hub, arm, tip trace, top view, series.

Entities (``sim_time`` timeline, sent in bulk with ``send_columns``):

- ``slew/<variant>/arm`` (``Boxes3D``: root piece and segments of the MuJoCo chain),
  ``slew/<variant>/hub`` (``Boxes3D`` turning with θ), ``slew/<variant>/tip_trace``
  (``LineStrips3D``: the tip's path so far), ``slew/<variant>/rigid_line`` (the rigid line
  from the axis through the clamp: the tip's distance from it is the line-of-sight error);
- ``top/<variant>/...``: the same in the horizontal plane (``LineStrips2D``), the top view;
- ``timeseries/<signal>/<variant>`` (``Scalars``) for every recorded signal of every variant
  (modal records too);
- ``scenario`` (markdown): the summary table.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from avc_mj.core.files import atomic_path
from avc_mj.core.record import Record
from avc_mj.results.rerun_log import SIM_TIMELINE, seconds_to_ns, series_entity

# Display choices (not physics): colours of the arm, the hub and the traces.
_ARM_RGBA = [170, 170, 185, 255]
_HUB_RGBA = [90, 90, 100, 255]
_TRACE_RGBA = [230, 120, 30, 255]
_RIGID_RGBA = [60, 160, 60, 255]


def _part(name: str) -> str:
    return rr.escape_entity_path_part(name)


def _log_series(rs: rr.RecordingStream, rec: Record) -> None:
    index = [rr.TimeColumn(SIM_TIMELINE, duration=seconds_to_ns(rec.t_s))]
    for sig in rec.signal_widths:
        rs.send_columns(
            series_entity(sig, rec.name),
            indexes=index,
            columns=rr.Scalars.columns(scalars=np.asarray(rec.signal(sig))),
        )


def _log_arm(rs: rr.RecordingStream, rec: Record, hub_radius_m: float, reach_m: float) -> None:
    fr = rec.frames
    nf = rec.n_frames
    if nf == 0 or rec.geometry is None:
        return
    base, top = f"slew/{_part(rec.name)}", f"top/{_part(rec.name)}"
    index = [rr.TimeColumn(SIM_TIMELINE, duration=seconds_to_ns(fr.t_s))]
    ns = rec.n_segments
    pos = np.asarray(fr.segment_pos_m)
    quat = np.asarray(fr.segment_quat_wxyz)[..., [1, 2, 3, 0]]
    rs.log(
        f"{base}/arm",
        rr.Boxes3D.from_fields(
            half_sizes=rec.geometry.segment_half_size_m, colors=np.tile(_ARM_RGBA, (ns, 1))
        ),
        static=True,
    )
    rs.send_columns(
        f"{base}/arm",
        indexes=index,
        columns=rr.Boxes3D.columns(
            centers=pos.reshape(-1, 3), quaternions=quat.reshape(-1, 4)
        ).partition([ns] * nf),
    )
    # hub angle at the frame times, from the signal
    theta = np.interp(fr.t_s, rec.t_s, rec.signal("theta_rad"))
    half_h = rec.geometry.segment_half_size_m[0, 2]
    hub_q = np.column_stack([np.zeros((nf, 2)), np.sin(theta / 2), np.cos(theta / 2)])
    rs.log(
        f"{base}/hub",
        rr.Boxes3D.from_fields(
            half_sizes=[[hub_radius_m, 0.5 * hub_radius_m, half_h]], colors=[_HUB_RGBA]
        ),
        static=True,
    )
    rs.send_columns(
        f"{base}/hub",
        indexes=index,
        columns=rr.Boxes3D.columns(centers=np.zeros((nf, 3)), quaternions=hub_q),
    )
    tip_all = rec.signal("tip_xy_m")
    tip_xy = np.column_stack([np.interp(fr.t_s, rec.t_s, tip_all[:, i]) for i in range(2)])
    traces3 = [np.column_stack([tip_xy[: k + 1], np.zeros(k + 1)]) for k in range(nf)]
    rigid = np.stack(
        [np.zeros((nf, 2)), reach_m * np.column_stack([np.cos(theta), np.sin(theta)])], 1
    )
    rs.send_columns(
        f"{base}/tip_trace",
        indexes=index,
        columns=rr.LineStrips3D.columns(strips=traces3, colors=[_TRACE_RGBA] * nf),
    )
    rs.send_columns(
        f"{base}/rigid_line",
        indexes=index,
        columns=rr.LineStrips3D.columns(
            strips=[np.column_stack([r, np.zeros(2)]) for r in rigid], colors=[_RIGID_RGBA] * nf
        ),
    )
    rs.send_columns(
        f"{top}/arm",
        indexes=index,
        columns=rr.LineStrips2D.columns(strips=list(pos[:, :, :2]), colors=[_ARM_RGBA] * nf),
    )
    rs.send_columns(
        f"{top}/tip_trace",
        indexes=index,
        columns=rr.LineStrips2D.columns(
            strips=[t[:, :2] for t in traces3], colors=[_TRACE_RGBA] * nf
        ),
    )
    rs.send_columns(
        f"{top}/rigid_line",
        indexes=index,
        columns=rr.LineStrips2D.columns(strips=list(rigid), colors=[_RIGID_RGBA] * nf),
    )


def build_slew_blueprint(records: list[Record]) -> rrb.Blueprint:
    """3D views per MuJoCo variant | top views | time series | scenario text."""
    three_d = [r for r in records if r.n_frames]
    signals = sorted({s for r in records for s in r.signal_widths})
    views_3d = [rrb.Spatial3DView(origin=f"slew/{_part(r.name)}", name=r.name) for r in three_d]
    views_top = [
        rrb.Spatial2DView(origin=f"top/{_part(r.name)}", name=f"top {r.name}") for r in three_d
    ]
    series = [rrb.TimeSeriesView(origin=f"timeseries/{_part(s)}", name=s) for s in signals]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Tabs(*views_3d, name="3D"),
            rrb.Tabs(*views_top, name="Top"),
            rrb.Tabs(*series, name="Series"),
            rrb.TextDocumentView(origin="scenario", name="Scenario"),
        )
    )


def write_slew_recording(
    path: str | os.PathLike,
    records: list[Record],
    scenario_markdown: str,
    *,
    hub_radius_m: float,
    reach_m: float,
    app_id: str = "avc-mj",
) -> Path:
    """Write slewing records to one .rrd (it appears only when complete).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.
    records : list of Record
        MuJoCo records (with 3D frames) and modal records (series only).
    scenario_markdown : str
        Text of the scenario view (the summary table).
    hub_radius_m, reach_m : float
        Hub drawing size and the rigid line's length (R + L).
    """
    with atomic_path(path) as tmp:
        rs = rr.RecordingStream(app_id)
        rs.set_log_time_enabled(False)
        rs.save(tmp, default_blueprint=build_slew_blueprint(records))
        try:
            rs.log("slew", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            doc = rr.TextDocument(scenario_markdown, media_type=rr.MediaType.MARKDOWN)
            rs.log("scenario", doc, static=True)
            for rec in records:
                _log_series(rs, rec)
                _log_arm(rs, rec, hub_radius_m, reach_m)
        finally:
            rs.flush(timeout_sec=60.0)
            rs.disconnect()
    return Path(path)
