"""``avc-mj run``: every variant of a scenario in MuJoCo, metrics, files, a Rerun recording.

Outputs in the run directory (each file written whole, via a temporary name): ``summary.json``
(per variant: status, metrics, voltage-limit use), ``timeseries.npz``, PNG plots and
``recording.rrd``. A run stopped by divergence or Ctrl-C still writes what it recorded, and
``summary.json`` says how each variant ended.
"""

from __future__ import annotations

import datetime as _dt
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from avc_mj.mj.aero_callback import AeroCallback
from avc_mj.runs.control_setup import linear_eigenvalues, make_controller
from avc_mj.core.errors import AvcMjError
from avc_mj.analysis.metrics import dominant_mode, response_metrics, voltage_metrics
from avc_mj.mj.build import build_wing
from avc_mj.modal.model import ModalModel
from avc_mj.modal.aero import aeroelastic_state_space
from avc_mj.core.files import atomic_write_json, save_records_npz
from avc_mj.core.record import Record
from avc_mj.runs.scenario import Scenario, build_gust
from avc_mj.bridge.modal_filter import ModalMeasurement
from avc_mj.mj.sim import SimOptions, simulate
from avc_mj.mj.trim import static_equilibrium


@dataclass
class RunResult:
    scenario: Scenario
    out_dir: Path
    records: list[Record] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)


def default_out_dir(scenario: Scenario, root: Path | None = None) -> Path:
    """``runs/<scenario>-<UTC timestamp>/``."""
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    return (root or Path("runs")) / f"{scenario.name}-{stamp}"


class _Progress:
    def __init__(self, label: str, enabled: bool) -> None:
        self.label, self.enabled, self.last = label, enabled, -1

    def __call__(self, frac: float) -> None:
        pct = int(100 * frac)
        if self.enabled and pct != self.last:
            self.last = pct
            bar = "#" * (pct // 5)
            sys.stderr.write(f"\r  {self.label:<24} [{bar:<20}] {pct:3d}%")
            if pct >= 100:
                sys.stderr.write("\n")
            sys.stderr.flush()


def run_scenario(
    scenario: Scenario,
    out_dir: Path,
    *,
    seed: int | None = None,
    rerun: bool | None = None,
    progress: bool = True,
) -> RunResult:
    """Run every variant, then write the outputs (also after a divergence or Ctrl-C)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result = RunResult(scenario, out_dir)
    seed = scenario.seed if seed is None else seed
    gust = build_gust(scenario, seed)
    t_free = _free_decay_start(scenario, gust)
    models: dict[str, Any] = {}
    metrics: dict[str, Any] = {}
    try:
        for variant in scenario.variants:
            wing = scenario.wing_for(variant)
            key = repr(sorted(variant.wing_overrides.items()))
            if key not in models:
                models[key] = build_wing(wing)
            wm = models[key]
            design = ModalModel(wing, scenario.design_bending_modes, scenario.design_torsion_modes)
            aero = wing.aero if scenario.aero else None
            if aero is not None and scenario.design_with_aero:
                plant = aeroelastic_state_space(design, aero, scenario.spanwise)
            else:
                plant = design.state_space()
            controller = make_controller(
                variant.controller,
                design,
                plant,
                file=str(scenario.source),
                field=f"variants[{variant.name}]",
            )
            options = SimOptions(
                scenario.duration_s,
                sample_period_s=scenario.sample_period_s,
                frame_period_s=scenario.frame_period_s,
            )
            qpos0 = None
            if aero is not None and scenario.start_from_trim:
                cb = AeroCallback(wm, aero)
                if np.any(cb.coef[[0, 5, 10]] != 0.0):  # a steady load: start at trim
                    qpos0 = static_equilibrium(cb)
            rec = simulate(
                wm,
                options,
                name=variant.name,
                qpos0=qpos0,
                controller=controller,
                measurement=ModalMeasurement(wm, design, qpos0) if controller is not None else None,
                aero=aero,
                gust=gust,
                spanwise=scenario.spanwise,
                tip_load=scenario.load,
                progress=_Progress(variant.name, progress),
            )
            rec.meta.update(
                controller=variant.controller.kind,
                clipped_calls=getattr(getattr(controller, "last_clip", None), "clipped_calls", 0),
                v_max_v=float(np.max(design.v_max_v)) if design.n_patches else 0.0,
            )
            result.records.append(rec)
            metrics[variant.name] = variant_metrics(rec, design, scenario, t_free)
            metrics[variant.name]["linear_eigenvalues"] = {
                k: [[z.real, z.imag] for z in v]
                for k, v in linear_eigenvalues(controller, plant).items()
            }
            if rec.status == "interrupted":
                break
    except KeyboardInterrupt:
        for rec in result.records:
            if rec.status == "running":
                rec.set_status("interrupted", "interrupted")
    finally:
        result.summary = summary_dict(scenario, seed, result.records, metrics)
        result.files = write_outputs(result, rerun=scenario.rerun if rerun is None else rerun)
    return result


def _free_decay_start(scenario: Scenario, gust: object | None) -> float:
    """When the structure is free: after the tip load's release or the discrete gust."""
    t = 0.0
    if scenario.load is not None:
        t = max(t, scenario.load.hold_s + getattr(scenario.load, "ramp_s", 0.0))
    gust_end = getattr(gust, "duration_s", None)
    if (
        isinstance(gust_end, float)
        and scenario.gust
        and scenario.gust.get("type") != "dryden_vertical"
    ):
        start = float(scenario.gust.get("start_m", 0.0)) / max(scenario.speed_m_s or 1.0, 1e-9)
        t = max(t, start + gust_end)
    return t


def variant_metrics(
    rec: Record, design: ModalModel, scenario: Scenario, free_decay_start_s: float
) -> dict[str, Any]:
    """Peaks, RMS, settling, voltages and identified damping of one record."""
    t = rec.t_s
    out: dict[str, Any] = {"status": rec.status, "status_detail": rec.status_detail}
    if len(t) < 3:
        return out
    t0 = free_decay_start_s
    decayed = t0 < t[-1]  # a stopped run may end before the free decay starts
    for sig in ("tip_w_m", "tip_theta_rad", "root_bending_nm", "root_torque_nm"):
        out[sig] = response_metrics(t, rec.signal(sig), t_start_s=0.0)
        out[sig]["settling_time_s"] = (
            response_metrics(t, rec.signal(sig), t_start_s=t0)["settling_time_s"]
            if decayed
            else None
        )
    if design.n_patches:
        out["voltage"] = voltage_metrics(t, rec.signal("voltage_v"), design.v_max_v)
    out["clipped_calls"] = rec.meta.get("clipped_calls", 0)
    bend = [m.omega_rad_s for m in design.modes if m.kind != "torsion"]
    tors = [m.omega_rad_s for m in design.modes if m.kind == "torsion"]
    split = math.sqrt(bend[0] * tors[0]) if bend and tors else None
    bands = {
        "bending": ("tip_w_m", (0.3 * bend[0], split or 3.0 * bend[0])) if bend else None,
        "torsion": ("tip_theta_rad", (split or 0.3 * tors[0], 3.0 * tors[0])) if tors else None,
    }
    ident: dict[str, Any] = {}
    if scenario.gust is not None and scenario.gust.get("type") == "dryden_vertical":
        out["identified"] = {"skipped": "continuous turbulence: the record has no free decay"}
        return out
    for label, spec in bands.items():
        if spec is None or rec.status != "completed" or not decayed:
            continue
        sig, band = spec
        y = rec.signal(sig)
        if not np.any(np.abs(y[t >= t0]) > 0):
            continue
        try:
            dm = dominant_mode(t, y, t_start_s=t0, band_rad_s=band)
            ident[label] = {
                "omega_rad_s": dm["omega_rad_s"],
                "damping_ratio": dm["damping_ratio"],
                "method": dm["method"],
                "cross_check_agreed": dm.get("agreed"),
            }
        except (AvcMjError, ValueError, np.linalg.LinAlgError) as exc:
            ident[label] = {"error": str(exc)}
    out["identified"] = ident
    return out


def summary_dict(
    scenario: Scenario, seed: int, records: list[Record], metrics: dict[str, Any]
) -> dict[str, Any]:
    variants = {}
    first = records[0].name if records else None
    for rec in records:
        m = dict(metrics.get(rec.name, {}))
        m["status"], m["status_detail"] = rec.status, rec.status_detail
        m["controller"] = rec.meta.get("controller")
        m["timestep_s"] = rec.meta.get("timestep_s")
        m["integrator"] = rec.meta.get("integrator")
        if first is not None and rec.name != first and first in metrics:
            m["reduction_vs_first_pct"] = {
                sig: _reduction(metrics[first], m, sig)
                for sig in ("tip_w_m", "tip_theta_rad", "root_bending_nm")
            }
        variants[rec.name] = m
    not_run = [v.name for v in scenario.variants if v.name not in variants]
    for name in not_run:
        variants[name] = {"status": "not run", "status_detail": "the run stopped before it"}
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "source": str(scenario.source),
        "seed": seed,
        "duration_s": scenario.duration_s,
        "variants": variants,
    }


def _reduction(base: dict, other: dict, sig: str) -> float | None:
    try:
        b, o = base[sig]["peak"], other[sig]["peak"]
    except (KeyError, TypeError):
        return None
    return None if not b else 100.0 * (1.0 - o / b)


def write_outputs(result: RunResult, rerun: bool = True) -> list[Path]:
    """summary.json, timeseries.npz, PNG plots and recording.rrd, each written atomically."""
    out, files = result.out_dir, []
    files.append(atomic_write_json(out / "summary.json", result.summary))
    if result.records:
        files.append(save_records_npz(out / "timeseries.npz", result.records))
        if result.scenario.plots:
            from avc_mj.results.plots import plot_standard_set

            files += plot_standard_set(out, result.records)
        if rerun:
            from avc_mj.results.rerun_log import write_recording

            text = result.scenario.source.read_text(encoding="utf-8")
            sc = result.scenario
            md = f"# {sc.name}\n\n{sc.description}\n\n```toml\n{text}\n```\n"
            files.append(write_recording(out / "recording.rrd", result.records, md))
    return files


def _get(m: dict[str, Any], *keys: str) -> float:
    """Nested lookup in a summary entry; NaN when absent."""
    for k in keys:
        if not isinstance(m, dict) or m.get(k) is None:
            return float("nan")
        m = m[k]
    return m  # type: ignore[return-value]


def format_table(summary: dict[str, Any]) -> str:
    """The summary table printed by ``avc-mj run``."""
    head = (
        f"{'variant':<22} {'status':<10} {'tip w pk m':>11} {'tip th pk rad':>13} "
        f"{'root M pk N·m':>13} {'V pk':>7} {'settle s':>8} {'ζ bend':>7} {'ζ tors':>7} "
        f"{'Δw %':>6} {'Δθ %':>6}"
    )
    lines = [head, "-" * len(head)]
    for name, m in summary["variants"].items():
        red = m.get("reduction_vs_first_pct") or {}
        cells = [
            f"{name:<22} {m.get('status', ''):<10}",
            f"{_get(m, 'tip_w_m', 'peak'):>11.4g}",
            f"{_get(m, 'tip_theta_rad', 'peak'):>13.4g}",
            f"{_get(m, 'root_bending_nm', 'peak'):>13.4g}",
            f"{_get(m, 'voltage', 'peak_v'):>7.4g}",
            f"{_get(m, 'tip_w_m', 'settling_time_s'):>8.3g}",
            f"{_get(m, 'identified', 'bending', 'damping_ratio'):>7.4f}",
            f"{_get(m, 'identified', 'torsion', 'damping_ratio'):>7.4f}",
            f"{_fmt(red.get('tip_w_m')):>6}",
            f"{_fmt(red.get('tip_theta_rad')):>6}",
        ]
        lines.append(" ".join(cells))
    return "\n".join(lines)


def _fmt(x: float | None) -> str:
    return "" if x is None else f"{x:.1f}"
