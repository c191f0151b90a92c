"""Run folders written whole or not at all; interrupts, names and exit codes (issue 16)."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

import avc_mj.runs.case as case_mod
import avc_mj.runs.scenario_run as run_mod
from avc_mj.cli.main import main
from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import run_scenario

DATA = Path(__file__).resolve().parent / "data"
SHORT = DATA / "short_gust.toml"
EXPECTED = {"summary.json", "timeseries.npz", "tip_deflection.png"}


def _one_variant(tmp_path: Path, name: str = "short_gust", duration: float = 0.3) -> Path:
    text = SHORT.read_text(encoding="utf-8")
    text = text.replace('name = "short_gust"', f"name = {json.dumps(name)}")
    text = text.replace("duration_s = 1.5", f"duration_s = {duration}")
    text = text.replace("../../scenarios/wings/", str(DATA.parent.parent / "scenarios/wings") + "/")
    path = tmp_path / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", ["../../escaped", "/abs/path", "two\nlines", "a b", ".hidden"])
def test_unsafe_scenario_names_are_refused(tmp_path, name) -> None:
    with pytest.raises(ConfigError, match="names the run folder"):
        load_scenario(_one_variant(tmp_path, name))


def test_non_empty_out_is_refused_and_overwrite_replaces_it_whole(tmp_path) -> None:
    sc = load_scenario(_one_variant(tmp_path))
    out = tmp_path / "out"
    out.mkdir()
    (out / "stale.txt").write_text("from an earlier run")
    with pytest.raises(ArgumentError, match="--overwrite"):
        run_scenario(sc, out, rerun=False, progress=False)
    assert (out / "stale.txt").exists()  # refused before anything was touched
    res = run_scenario(sc, out, rerun=False, progress=False, overwrite=True)
    names = {p.name for p in out.iterdir()}
    assert "stale.txt" not in names and EXPECTED <= names
    assert res.out_dir == out and all(f.parent == out for f in res.files)
    assert not list(tmp_path.glob(".out.*"))  # no staging folder left behind


def test_unwritable_out_is_found_before_simulating(tmp_path, monkeypatch) -> None:
    calls = []
    monkeypatch.setattr(run_mod, "run_case", lambda *a, **k: calls.append(1))
    sc = load_scenario(_one_variant(tmp_path))
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for bad in (blocker, blocker / "under_a_file", Path("/proc/avc_mj_out")):
        with pytest.raises(ArgumentError, match="out"):
            run_scenario(sc, bad, rerun=False, progress=False)
    assert calls == []


def test_two_runs_into_the_same_folder_never_mix(tmp_path, monkeypatch) -> None:
    """The second run to finish finds the folder taken and keeps its own whole result
    beside it (what happens to two processes started into the same --out)."""
    sc = load_scenario(_one_variant(tmp_path))
    out = tmp_path / "out"
    real_commit = run_mod.run_folder.RunFolder.commit
    first = {}

    def commit_after_a_rival(self):
        if not first:  # a rival run finishes first, into the same destination
            first["started"] = True
            first["res"] = run_scenario(sc, out, seed=7, rerun=False, progress=False)
        return real_commit(self)

    monkeypatch.setattr(run_mod.run_folder.RunFolder, "commit", commit_after_a_rival)
    ours = run_scenario(sc, out, seed=3, rerun=False, progress=False)
    rival = first["res"]
    assert rival.out_dir == out and ours.out_dir != out and ours.out_dir.parent == out.parent
    for res, seed in ((rival, 7), (ours, 3)):
        summary = json.loads((res.out_dir / "summary.json").read_text())
        assert summary["seed"] == seed
        assert EXPECTED <= {p.name for p in res.out_dir.iterdir()}


def test_sigterm_ends_the_run_like_ctrl_c_with_exit_130(tmp_path, monkeypatch) -> None:
    class Terminating:
        period_s = 0.005

        def __call__(self, t_s, measurement):
            if t_s >= 0.1:
                os.kill(os.getpid(), signal.SIGTERM)
            return np.zeros(12)

    monkeypatch.setattr(case_mod, "make_controller", lambda *a, **k: Terminating())
    out = tmp_path / "o"
    code = main(["run", str(_one_variant(tmp_path)), "--out", str(out), "--quiet", "--no-rerun"])
    assert code == 130
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variants"]["open_loop"]["status"] == "interrupted"
    assert EXPECTED <= {p.name for p in out.iterdir()}


def test_a_signal_while_writing_cannot_tear_the_folder(tmp_path, monkeypatch) -> None:
    real_write = run_mod.write_outputs

    def write_with_a_ctrl_c(result, rerun=True):
        os.kill(os.getpid(), signal.SIGINT)  # held back until the folder is in place
        return real_write(result, rerun=rerun)

    monkeypatch.setattr(run_mod, "write_outputs", write_with_a_ctrl_c)
    out = tmp_path / "o"
    code = main(["run", str(_one_variant(tmp_path)), "--out", str(out), "--quiet", "--no-rerun"])
    assert code == 130
    assert EXPECTED <= {p.name for p in out.iterdir()}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["variants"]["open_loop"]["status"] == "completed"


def test_exit_codes(tmp_path) -> None:
    assert main(["run", str(tmp_path / "missing.toml")]) == 2
    out = tmp_path / "ok"
    assert main(["run", str(_one_variant(tmp_path)), "--out", str(out), "--quiet"]) == 0


def test_list_shows_every_shipped_scenario_valid(capsys) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "INVALID" not in out
    assert "demo_aircraft.toml" in out and "demo.toml" in out
