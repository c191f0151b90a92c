"""Slewing scenario files (``scenarios/slewing/*.toml``): typed, validated.

A scenario names a slewing-beam file, the reference path, the controller settings and the
variants (which parts of the decentralised control each one switches on). Format:
docs/slewing.md, "Scenario file".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from avc_mj.config.slewing import SlewingConfig, load_slewing
from avc_mj.config.tomlcheck import Table, load_toml
from avc_mj.core.errors import ConfigError


@dataclass(frozen=True)
class SlewVariant:
    """One variant: which controller parts are on."""

    name: str
    boundary_layer: bool = False
    ppf: bool = False
    counteraction: bool = False
    modal: bool = False  # also run the modal model (model-vs-model comparison)


@dataclass(frozen=True)
class SlewScenario:
    """One validated slewing scenario."""

    name: str
    description: str
    beam_file: Path
    beam: SlewingConfig
    duration_s: float
    control_period_s: float
    frame_period_s: float
    theta0_rad: float
    theta1_rad: float
    path_start_s: float
    path_duration_s: float
    surface_slope_1_s: float
    switching_gain_rad_s2: float
    boundary_layer_rad_s: float
    design_modes: int
    ppf_gain_fraction: float
    ppf_zeta: float
    counteraction_gain: float
    variants: tuple[SlewVariant, ...] = field(default_factory=tuple)
    source: str = "<memory>"

    @property
    def path_end_s(self) -> float:
        return self.path_start_s + self.path_duration_s

    def with_segments(self, segments: int) -> SlewScenario:
        """A copy whose beam uses ``segments`` MuJoCo segments."""
        return replace(self, beam=self.beam.with_model(segments=segments))


def load_slew_scenario(
    path: str | Path, beam_overrides: dict[str, Any] | None = None
) -> SlewScenario:
    """Read a slewing scenario and the beam file it names (relative to the scenario)."""
    path = Path(path)
    top = Table(load_toml(path), str(path))
    name = top.get_str("name")
    description = top.get_str("description", "")
    beam_rel = top.get_str("beam_file")
    beam_file = (path.parent / beam_rel).resolve()
    if not beam_file.is_file():
        raise top.error("beam_file", beam_rel, f"an existing file (looked for {beam_file})")
    beam = load_slewing(beam_file, beam_overrides)
    duration = top.get_positive("duration_s")
    period = top.get_positive("control_period_s", 1e-3)
    frame = top.get_positive("frame_period_s", 0.02)
    p = top.get_table("path", required=True)
    theta0 = math.radians(p.get_float("start_deg", 0.0))
    theta1 = math.radians(p.get_float("end_deg"))
    start = p.get_float("start_s", 0.0, min=0.0)
    slew = p.get_positive("duration_s")
    p.finish()
    if start + slew > duration:
        raise top.error("duration_s", duration, f">= path end {start + slew} s")
    s = top.get_table("sliding_mode", required=True)
    slope = s.get_positive("surface_slope_1_s")
    gain = s.get_float("switching_gain_rad_s2", min=0.0)
    layer = s.get_positive("boundary_layer_rad_s")
    s.finish()
    v = top.get_table("vibration", required=True)
    modes = v.get_int("design_modes", beam.actuators.count, min=1)
    if modes > min(beam.actuators.count, beam.sensors.count, beam.model.modes):
        raise v.error(
            "design_modes",
            modes,
            "<= the numbers of actuators, of sensors and of kept modes (model.modes)",
        )
    fraction = v.get_float("ppf_gain_fraction", min=0.0, max=1.0, max_exclusive=True)
    zeta = v.get_positive("ppf_zeta")
    k_dc = v.get_float("counteraction_gain", min=0.0)
    v.finish()
    variants = []
    for t in top.get_table_list("variants"):
        variants.append(
            SlewVariant(
                name=t.get_str("name"),
                boundary_layer=t.get_bool("boundary_layer", False),
                ppf=t.get_bool("ppf", False),
                counteraction=t.get_bool("counteraction", False),
                modal=t.get_bool("modal", False),
            )
        )
        t.finish()
    top.finish()
    names = [x.name for x in variants]
    if not variants or len(set(names)) != len(names) or any("/" in x or not x for x in names):
        raise ConfigError(str(path), "variants", names, "one or more uniquely named [[variants]]")
    return SlewScenario(
        name, description, beam_file, beam, duration, period, frame, theta0, theta1, start,
        slew, slope, gain, layer, modes, fraction, zeta, k_dc, tuple(variants), str(path),
    )  # fmt: skip
