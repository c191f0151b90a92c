"""A run folder says exactly what ran (issue 16 item 15) and reports turbulence runs by their
statistics (item 17)."""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import pytest
from test_run_folder import _one_variant

from avc_mj.core import provenance
from avc_mj.runs.scenario import load_scenario
from avc_mj.runs.scenario_run import format_table, run_scenario

REPO = Path(__file__).resolve().parent.parent


def test_summary_embeds_inputs_versions_and_flight(tmp_path) -> None:
    path = _one_variant(tmp_path)
    res = run_scenario(load_scenario(path), tmp_path / "o", rerun=False, progress=False)
    s = json.loads((res.out_dir / "summary.json").read_text())
    text = path.read_text(encoding="utf-8")
    assert s["inputs"]["scenario_file"]["text"] == text
    assert s["inputs"]["scenario_file"]["sha256"] == hashlib.sha256(text.encode()).hexdigest()
    wing = Path(s["inputs"]["wing_file"]["path"]).read_text(encoding="utf-8")
    assert s["inputs"]["wing_file"]["text"] == wing
    assert s["software"]["versions"]["mujoco"] == provenance.versions()["mujoco"]
    sc = load_scenario(path)
    aero = sc.wing_for(sc.variants[0]).aero  # the wing file's flight condition
    assert s["flight"]["speed_m_s"] == pytest.approx(aero.speed_m_s, rel=1e-12)
    assert s["flight"]["rho_kg_m3"] == pytest.approx(aero.rho_kg_m3, rel=1e-12)
    assert s["model"]["segments"] == 8 and s["excitation"] == "discrete_gust"
    v = s["variants"]["open_loop"]
    assert v["timestep_s"] > 0 and v["integrator"]
    eig = v["linear_eigenvalues"]["open_loop"][0]
    assert eig["omega_rad_s"] == pytest.approx(abs(complex(eig["real"], eig["imag"])), rel=1e-12)
    assert eig["damping_ratio"] == pytest.approx(-eig["real"] / eig["omega_rad_s"], rel=1e-12)


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed: no reference")
def test_git_commit_is_the_checkouts_head() -> None:
    head = subprocess.run(
        ["git", "-C", str(REPO), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    if head.returncode != 0:
        pytest.skip(f"not a git checkout ({head.stderr.strip()}): nothing to compare with")
    assert provenance.git_commit(REPO / "avc_mj") == head.stdout.strip()


def test_turbulence_table_reports_statistics_not_settling() -> None:
    summary = {
        "excitation": "turbulence",
        "variants": {
            "open_loop": {
                "status": "completed",
                "tip_w_m": {"rms": 0.25, "peak": 0.75, "peak_to_rms": 3.0, "psd": {}},
                "tip_theta_rad": {"rms": 0.01},
                "root_bending_nm": {"rms": 100.0},
            }
        },
    }
    table = format_table(summary)
    assert "rms" in table.splitlines()[0] and "settle" not in table
    assert "0.25" in table and "3" in table


def test_recorded_sensor_noise_has_the_asked_snr_and_leaves_the_loop_alone(tmp_path) -> None:
    """``[outputs] sensor_noise_snr_db = 20``: the recorded sensor signals differ from the
    noiseless run by noise of 10 % of each channel's standard deviation (20 dB, to the
    sampling scatter of ~600 samples, 15 %), the voltages not at all."""
    import numpy as np

    path = _one_variant(tmp_path, duration=1.5)
    clean = run_scenario(load_scenario(path), tmp_path / "a", rerun=False, progress=False)
    text = path.read_text().replace("[outputs]\n", "[outputs]\nsensor_noise_snr_db = 20.0\n")
    path.write_text(text)
    noisy = run_scenario(load_scenario(path), tmp_path / "b", rerun=False, progress=False)
    a = np.load(clean.out_dir / "timeseries.npz")
    b = np.load(noisy.out_dir / "timeseries.npz")
    x, y = a["pd/sensor"], b["pd/sensor"]
    ratio = np.std(y - x, axis=0) / np.std(x, axis=0)
    np.testing.assert_allclose(ratio, 0.1, rtol=0.15)
    np.testing.assert_array_equal(a["pd/voltage_v"], b["pd/voltage_v"])
    summary = json.loads((noisy.out_dir / "summary.json").read_text())
    assert summary["recorded_sensor_noise_snr_db"] == 20.0


def test_a_scenario_flies_on_the_modal_model_too(tmp_path) -> None:
    """``avc-mj run --model modal``: the same scenario on the design model's state space
    (2 + 2 modes, exact ZOH): the tip deflection peak within 3 % of MuJoCo's (its 2 + 2
    modes are 1.3 % stiff in bending, docs: `avc-mj modes`), the twist within 5 %."""
    import numpy as np

    path = _one_variant(tmp_path, duration=1.5)
    peaks = {}
    for model in ("mujoco", "modal"):
        res = run_scenario(
            load_scenario(path), tmp_path / model, rerun=False, progress=False, model=model
        )
        rec = res.records[1]  # the piezo-damping variant (a closed loop)
        assert rec.status == "completed"
        peaks[model] = [np.abs(rec.signal(k)).max() for k in ("tip_w_m", "tip_theta_rad")]
    assert peaks["modal"][0] == pytest.approx(peaks["mujoco"][0], rel=0.03)
    assert peaks["modal"][1] == pytest.approx(peaks["mujoco"][1], rel=0.05)
