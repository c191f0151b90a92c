"""Campaigns: case construction, the SQLite store, resuming after a kill, local vs dask,
the linear screen against MuJoCo, BLAS threads (issue 14 items 3-5)."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from avc_mj.core.errors import ConfigError
from avc_mj.data import scenarios_dir
from avc_mj.physics.gusts import FOOT_M
from avc_mj.runs.campaign import (
    build_case,
    cs25_reference_velocity_m_s,
    isa_density_kg_m3,
    load_campaign,
    run_campaign,
)
from avc_mj.runs.campaign_db import CampaignDB
from avc_mj.runs.scenario import build_gust

SCENARIO = scenarios_dir() / "uav_gust_1cos.toml"


def _write(tmp: Path, body: str, name: str = "c.toml") -> Path:
    p = tmp / name
    p.write_text(f'scenario = "{SCENARIO.as_posix()}"\n' + body, encoding="utf-8")
    return p


SMALL = """
name = "small"
duration_s = 0.4
segments = 8
sampling = "grid"
[gust]
reference_velocity_m_s = 0.25
[axes]
gradient_ft = { min = 30.0, max = 350.0, count = 3 }
variant = ["open_loop", "lqr+piezo_damping"]
"""


def test_isa_and_regulation():
    # ISA tables (ICAO Doc 7488): 1.2250 kg/m3 at 0 m, 0.36480 at 11 km, 0.088910 at 20 km
    assert isa_density_kg_m3(0.0) == pytest.approx(1.2250, rel=1e-4)
    assert isa_density_kg_m3(11000.0) == pytest.approx(0.36480, rel=2e-4)
    assert isa_density_kg_m3(20000.0) == pytest.approx(0.088910, rel=2e-4)
    # CS-25.341(a)(5)(i) U_ref table points
    assert cs25_reference_velocity_m_s(0.0) == pytest.approx(17.07)
    assert cs25_reference_velocity_m_s(4572.0) == pytest.approx(13.41)
    assert cs25_reference_velocity_m_s(18288.0) == pytest.approx(6.36)


def test_case_gust_follows_regulation(tmp_path):
    c = load_campaign(_write(tmp_path, SMALL))
    pts = c.points()
    assert len(pts) == 6
    case = build_case(c, {"gradient_ft": 350.0, "variant": "open_loop"})
    gust = build_gust(case.scenario, 0)
    rho = 0.0889  # the wing file's density
    # U_ds = U_ref F_g (H/350)^(1/6) EAS, to true airspeed by sqrt(rho0/rho)
    assert gust.design_velocity_m_s == pytest.approx(0.25 / np.sqrt(rho / 1.225), rel=1e-12)
    assert gust.gradient_m == pytest.approx(350.0 * FOOT_M, rel=1e-12)
    small = build_gust(build_case(c, {"gradient_ft": 30.0, "variant": "open_loop"}).scenario, 0)
    assert small.design_velocity_m_s / gust.design_velocity_m_s == pytest.approx(
        (30.0 / 350.0) ** (1 / 6), rel=1e-12
    )


def test_bad_axis_names_file_field_value(tmp_path):
    with pytest.raises(ConfigError) as e:
        load_campaign(_write(tmp_path, SMALL.replace("count = 3", "count = 3, max2 = 1")))
    assert "axes.gradient_ft" in str(e.value)
    with pytest.raises(ConfigError) as e:
        load_campaign(_write(tmp_path, SMALL.replace("min = 30.0", "min = 20.0")))
    assert "20.0" in str(e.value) and "30" in str(e.value)
    with pytest.raises(ConfigError):
        load_campaign(_write(tmp_path, SMALL.replace('"open_loop", ', '"nope", ')))


def test_monte_carlo_is_seeded(tmp_path):
    body = SMALL.replace('sampling = "grid"', 'sampling = "monte_carlo"\ncases = 5\nseed = 3')
    body = body.replace(", count = 3", "")
    a = load_campaign(_write(tmp_path, body)).points()
    b = load_campaign(_write(tmp_path, body, "d.toml")).points()
    assert a == b and len(a) == 5
    assert all(30.0 <= p["gradient_ft"] <= 350.0 for p in a)


def _metrics_by_hash(out: Path) -> dict[str, dict]:
    """Each case's MuJoCo metrics in a campaign folder's database, by case hash."""
    with CampaignDB(out / "campaign.sqlite") as db:
        return {r["hash"]: r["metrics"] for r in db.rows()}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("camp")
    c = load_campaign(_write(tmp, SMALL))
    summary = run_campaign(c, tmp / "out", engine="local", workers=1, plots=True)
    return c, tmp, summary


def test_local_campaign_rows_and_files(local_run):
    c, tmp, summary = local_run
    assert summary["cases"] == 6 and summary["done"] == 6 and summary["failed"] == 0
    with CampaignDB(tmp / "out" / "campaign.sqlite") as db:
        rows = db.rows()
    assert len(rows) == 6 and all(r["status"] == "completed" for r in rows)
    for r in rows:
        assert r["metrics"]["root_bending_nm_max"] >= r["metrics"]["root_bending_nm_min"]
        assert r["run_time_s"] > 0
    lines = (tmp / "out" / "cases.csv").read_text().splitlines()
    assert len(lines) == 7 and "lin_root_shear_n_max" in lines[0]
    env = json.loads((tmp / "out" / "envelope.json").read_text())
    assert env["critical_cases"]
    for f in ("tuning_curve_mujoco.png", "correlated_loads_linear.png", "envelope.txt"):
        assert (tmp / "out" / f).stat().st_size > 0
    # a second call finds everything done and runs nothing
    again = run_campaign(c, tmp / "out", workers=1, plots=False)
    assert again["ran"] == 0 and again["already_done"] == 6


def test_dask_engine_identical(local_run):
    pytest.importorskip(
        "distributed", reason="the cluster extra is not installed (make test installs it)"
    )
    c, tmp, _ = local_run
    summary = run_campaign(c, tmp / "dask", engine="dask", workers=2, plots=False)
    assert summary["done"] == 6
    ra = _metrics_by_hash(tmp / "out")
    rb = _metrics_by_hash(tmp / "dask")
    assert ra.keys() == rb.keys()
    for h in ra:  # bit for bit
        assert {k: v for k, v in ra[h].items()} == {k: v for k, v in rb[h].items()}


def test_killed_campaign_resumes_with_the_rest(local_run, tmp_path):
    c, tmp, _ = local_run
    out = tmp_path / "killed"
    code = (
        "import sys; from avc_mj.runs.campaign import load_campaign, run_campaign\n"
        "if __name__ == '__main__':\n"
        f"    run_campaign(load_campaign(r'{tmp / 'c.toml'}'), r'{out}', workers=1, plots=False)\n"
    )
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-c", code], env=env)
    db_path = out / "campaign.sqlite"
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        if db_path.exists():
            with sqlite3.connect(db_path, timeout=10) as con:
                try:
                    done = con.execute(
                        "SELECT COUNT(*) FROM cases WHERE status = 'completed'"
                    ).fetchone()[0]
                except sqlite3.OperationalError:
                    done = 0
            if done >= 2:
                break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert 2 <= done < 6, f"killed after {done} cases"
    with CampaignDB(db_path) as db:
        finished = sum(1 for r in db.rows() if r["status"] == "completed")
    summary = run_campaign(c, out, workers=1, plots=False)
    assert summary["already_done"] == finished
    assert summary["ran"] == 6 - finished
    assert summary["done"] == 6
    with CampaignDB(out / "campaign.sqlite") as a, CampaignDB(tmp / "out" / "campaign.sqlite") as b:
        assert {r["hash"]: r["metrics"] for r in a.rows()} == {
            r["hash"]: r["metrics"] for r in b.rows()
        }


def test_mujoco_loop_runs_on_one_blas_thread(monkeypatch):
    """The simulator holds the BLAS pools to one thread whatever the environment says."""
    from threadpoolctl import threadpool_info

    from avc_mj.core.threads import blas_threads

    with blas_threads():
        assert all(i["num_threads"] == 1 for i in threadpool_info() if i["user_api"] == "blas")
    monkeypatch.setenv("AVC_MJ_BLAS_THREADS", "0")
    with pytest.raises(ConfigError):
        with blas_threads():
            pass


def test_native_callback_campaign_equals_the_python_callback(
    local_run, tmp_path, monkeypatch
) -> None:
    """The campaign flown with the Python callback ($AVC_MJ_AERO_CALLBACK=python, the
    interpreted kernel) gives the native default's envelope: every peak equal to 1e-12 of
    the signal's largest magnitude over the cases (the records agree to that:
    tests/test_native_callback.py)."""
    c, tmp, _ = local_run
    monkeypatch.setenv("AVC_MJ_AERO_CALLBACK", "python")
    summary = run_campaign(c, tmp_path / "py", workers=1, plots=False)
    assert summary["done"] == 6
    native = _metrics_by_hash(tmp / "out")
    python = _metrics_by_hash(tmp_path / "py")
    assert native.keys() == python.keys()
    peaks = [k for k in next(iter(native.values())) if k.endswith(("_max", "_min"))]
    assert "root_bending_nm_max" in peaks
    for k in peaks:
        stem = k.rsplit("_", 1)[0]
        scale = max(max(abs(m[stem + "_max"]), abs(m[stem + "_min"])) for m in python.values())
        assert scale > 0.0, k
        for h in native:
            assert abs(native[h][k] - python[h][k]) <= 1e-12 * scale, (k, h)


def test_progress_redraws_only_on_a_terminal():
    """Issue 16 item 16 for campaigns: a log file gets one line per tenth, no carriage
    returns; a terminal gets the redrawn bar."""
    import io

    from avc_mj.runs.campaign import Progress

    log = io.StringIO()
    p = Progress(total=40, stream=log)
    for _ in range(40):
        p.tick()
    text = log.getvalue()
    assert "\r" not in text and text.count("\n") == 10 and "40/40 cases" in text

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    p = Progress(total=3, stream=tty)
    for _ in range(3):
        p.tick()
    assert tty.getvalue().count("\r") == 3 and tty.getvalue().endswith("\n")


CRITICAL = """
name = "critical"
duration_s = 10.0
segments = 32
sampling = "grid"
[gust]
reference_velocity_m_s = 0.1
[axes]
gradient_ft = [350.0]
speed_m_s = [27.0]
altitude_m = [19000.0]
variant = ["open_loop", "lqr+piezo_damping"]
[linear]
bending_modes = 16
torsion_modes = 16
"""


def test_linear_screen_within_two_percent_of_mujoco(tmp_path):
    """The shipped campaign's largest gust (H = 350 ft at 27 m/s, 19 km), open loop and
    Kalman LQR + piezo damping: the linear screen's envelope (16 + 16 modes, balanced
    truncation, outputs at the record's 2 ms instants) against MuJoCo's (32 segments,
    geometrically exact) within the 2 % of issue 14, each quantity judged against its
    largest value (envelope.compare_linear)."""
    c = load_campaign(_write(tmp_path, CRITICAL))
    summary = run_campaign(c, tmp_path / "out", workers=2, linear_only=True, plots=False)
    env = json.loads((tmp_path / "out" / "envelope.json").read_text())
    cmp = env["linear_vs_mujoco"]
    worst = max(cmp["rows"], key=lambda r: r["rel"])
    print(
        f"linear vs MuJoCo on {cmp['cases']} cases: max {100 * worst['rel']:.2f} % "
        f"({worst['metric']}: {worst['linear']:.4g} vs {worst['mujoco']:.4g}); "
        f"screen order {env['linear_timing']['reduced_order']}"
    )
    assert summary["done"] == 2 and cmp["cases"] == 2
    assert cmp["max_rel_difference"] <= 0.02
    validity = env["linear_validity"]
    print(f"tip deflection {100 * validity['tip_deflection_fraction']:.2f} % of the span")
    assert validity["within"] and summary["linear_in_range"]


def test_linear_validity_flags_a_screen_beyond_its_range(tmp_path):
    """The screen's largest tip deflection against ``[linear] max_tip_deflection_fraction``
    (16 m half-span): 1.0 m is within 7 %, 2.45 m (the U_ref 0.25 campaign's) is not."""
    from avc_mj.runs.campaign import linear_validity

    c = load_campaign(_write(tmp_path, CRITICAL))
    span = c.scenario.wing_for(c.scenario.variants[0]).span_m
    assert span == pytest.approx(16.0)
    for tip, within in ((1.0, True), (2.45, False), (-2.45, False)):
        env = {"tip_w_m": {"max": max(tip, 0.0), "min": min(tip, 0.0), "max_case": "a",
                           "min_case": "b"}}  # fmt: skip
        v = linear_validity(c, env)
        assert v["within"] is within and v["tip_deflection_fraction"] == pytest.approx(
            abs(tip) / span
        )
        assert v["case"] == ("a" if tip > 0 else "b")
