"""Campaign throughput: cases per second of the linear screen and of MuJoCo.

    python benchmarks/campaign.py [--campaign FILE] [--mujoco-cases N] [--workers W]
                                  [--backend native|numba|python] [--skip-linear] [--json]

The linear screen runs over every case of the campaign (default: the shipped
``scenarios/campaigns/uav_wing_gust_1000.toml``); MuJoCo runs its first N cases on W local
processes into a temporary folder, and the time the whole campaign would take at that rate
is printed (the measured rate includes the process start-up and the first case of each
flight condition, whose set-up is then remembered by the worker, so it is pessimistic for a
short N). ``--backend`` selects the aero callback (``$AVC_MJ_AERO_CALLBACK``, inherited by
the workers; default: the native hook).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

from avc_mj.data import scenarios_dir
from avc_mj.mj.unsteady_callback import BACKEND_ENV, BACKENDS, default_backend
from avc_mj.runs.campaign import evaluate, linear_screen, load_campaign
from avc_mj.runs.engines import default_workers, run_tasks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--campaign", default=str(scenarios_dir() / "campaigns/uav_wing_gust_1000.toml")
    )
    ap.add_argument("--mujoco-cases", type=int, default=8)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--backend", choices=BACKENDS, default=None)
    ap.add_argument("--skip-linear", action="store_true", help="MuJoCo only")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.backend is not None:
        os.environ[BACKEND_ENV] = a.backend
    c = load_campaign(a.campaign)
    keyed = [(c.case_hash(p), p) for p in c.points()]
    lin = {"cases_per_s": float("nan"), "wall_s": float("nan")}
    if not a.skip_linear:
        _, lin = linear_screen(c, keyed)
    workers = a.workers or default_workers()
    tasks = [(h, c.case_for(p)) for h, p in keyed[: a.mujoco_cases]]
    with tempfile.TemporaryDirectory():
        t0 = time.perf_counter()
        rows = list(run_tasks(evaluate, tasks, workers=workers))
        wall = time.perf_counter() - t0
    per_case = [r["run_time_s"] for r in rows]
    mj_rate = len(rows) / wall if rows else float("nan")
    out = {
        "campaign": c.name,
        "cases": len(keyed),
        "linear_cases_per_s": lin["cases_per_s"],
        "linear_wall_s": lin["wall_s"],
        "linear_reduced_order": lin.get("reduced_order"),
        "linear_threads": lin.get("threads"),
        "mujoco_cases": len(rows),
        "mujoco_workers": workers,
        "aero_callback": default_backend(),
        "mujoco_cases_per_s": mj_rate,
        "mujoco_case_s_mean": sum(per_case) / len(per_case) if rows else float("nan"),
        "mujoco_timestep_s": rows[0]["metrics"].get("timestep_s") if rows else None,
        "mujoco_campaign_estimate_s": len(keyed) / mj_rate,
    }
    if a.json:
        print(json.dumps(out))
        return
    print(f"campaign {c.name}: {len(keyed)} cases")
    print(
        f"  linear screen : {lin['cases_per_s']:9.1f} cases/s ({lin['wall_s']:.2f} s for all; "
        f"{lin.get('reduced_order')} states after balanced truncation, "
        f"{lin.get('threads')} thread(s))"
    )
    if not rows:
        return
    print(
        f"  MuJoCo        : {mj_rate:9.3f} cases/s on {workers} process(es), "
        f"{out['aero_callback']} aero callback "
        f"({out['mujoco_case_s_mean']:.2f} s per case, dt = {out['mujoco_timestep_s']})"
    )
    print(
        f"  whole campaign in MuJoCo at this rate: {out['mujoco_campaign_estimate_s'] / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
