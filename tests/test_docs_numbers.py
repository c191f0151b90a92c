"""Numbers quoted in the README come from a run, and fail here when they drift (issue 16
item 23): the caption of docs/demo.png is checked against `avc-mj demo` itself, to the
digits it prints."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from avc_mj.cli.main import main

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def demo_summary(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("demo") / "run"
    assert main(["demo", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


def _caption() -> str:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    start = text.index("![The thesis UAV in free flight")
    return text[start : text.index("## Scenarios", start)]


def _quoted(pattern: str) -> list[float]:
    m = re.search(pattern, _caption().replace("\n", " "))
    assert m, f"the README caption no longer says {pattern!r}"
    return [float(g.replace("−", "-")) for g in m.groups()]


def _max_real(summary: dict, variant: str) -> float:
    return max(e["real"] for e in summary["eigenvalues"][variant])


def test_readme_caption_matches_the_demo(demo_summary) -> None:
    s = demo_summary
    (open_re,) = _quoted(r"max Re λ = \+([\d.]+) 1/s")
    assert round(_max_real(s, "open_loop"), 2) == open_re
    (closed_re,) = _quoted(r"max Re λ (−[\d.]+) 1/s for LQR \+ piezo")
    assert round(_max_real(s, "lqr_piezo"), 2) == closed_re
    rz_open, rz_ctrl = _quoted(r"R_z ([\d.]+) → ([\d.]+) m")
    stats = {v: s["variants"][v]["stats"] for v in ("open_loop", "lqr_piezo")}
    assert round(stats["open_loop"]["R_z_m"]["peak"], 2) == rz_open
    assert round(stats["lqr_piezo"]["R_z_m"]["peak"], 2) == rz_ctrl
    m_open, m_ctrl = _quoted(r"root bending moment (\d+) → (\d+) N·m")
    assert round(stats["open_loop"]["root_M_right_nm"]["peak"]) == m_open
    assert round(stats["lqr_piezo"]["root_M_right_nm"]["peak"]) == m_ctrl
