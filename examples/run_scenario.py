"""Run a shipped scenario from Python and read its run folder back.

Run: ``python examples/run_scenario.py [OUT_DIR]``. The run folder holds ``summary.json``,
``timeseries.npz`` (keys ``VARIANT/SIGNAL``), PNG plots and ``recording.rrd``.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from avc_mj.core.files import load_records_npz
from avc_mj.data import scenarios_dir
from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import format_table, run_scenario


def main(out: str | None = None, duration_s: float = 1.0) -> dict[str, float]:
    scenario = load_scenario(scenarios_dir() / "demo.toml")
    # a shorter copy for a quick look (Scenario is a frozen dataclass)
    from dataclasses import replace

    scenario = replace(scenario, duration_s=min(duration_s, scenario.duration_s))
    folder = Path(out) if out else Path(tempfile.mkdtemp()) / "demo"
    result = run_scenario(scenario, folder, rerun=False, progress=False)
    print(format_table(result.summary))
    summary = json.loads((result.out_dir / "summary.json").read_text())
    records = load_records_npz(result.out_dir / "timeseries.npz")
    peaks = {name: float(abs(r["tip_w_m"]).max()) for name, r in records.items()}
    print(f"run folder: {result.out_dir}")
    print(f"variants: {list(summary['variants'])}; peak tip w (m): {peaks}")
    return peaks


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
