"""`avc-mj compare`: modal vs MuJoCo on the shipped wings and a coupled stepped wing.

The tolerances asserted here are the ones of issue 3 §3 (docs/compare.md): at 32 segments
frequencies 0.5 %, MAC 0.99, per-volt generalized forces 2 %, static tip 0.5 %, response
NRMSE 3 %; at 16 segments frequencies 1 %. The helpers are checked against closed forms.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import WINGS, uniform_wing_dict

from avc_mj.analysis.compare import (
    CompareOptions,
    Tolerances,
    compare,
    fine_modal_model,
    integrator_accounting,
    mujoco_static_tip,
    nrmse,
    pair_modes,
    project_on_natural_modes,
    response_load,
    select_modes,
)
from avc_mj.bridge.projection import hinge_matrix
from avc_mj.cli import main as cli
from avc_mj.config.wing import load_wing, wing_from_dict
from avc_mj.core.errors import ArgumentError
from avc_mj.mj.build import build_wing
from avc_mj.mj.integrator import stability_limit_s
from avc_mj.modal.model import ModalModel

DATA = Path(__file__).resolve().parent / "data"
WING_FILES = {
    "thesis_uav_wing": WINGS / "thesis_uav_wing.toml",
    "thesis_beam": WINGS / "thesis_beam.toml",
    "coupled_stepped_wing": DATA / "coupled_stepped_wing.toml",
}
TOL = Tolerances()


@pytest.fixture(scope="module", params=list(WING_FILES))
def full(request):
    """The full comparison at 32 segments, once per wing."""
    result = compare(load_wing(WING_FILES[request.param]), CompareOptions(segments=32))
    print(f"\n{request.param} (32 segments):")
    for p in result.modes:
        print(
            f"  mode {p.modal_index} {p.kind:<8} {p.modal_omega_rad_s:.6g} vs "
            f"{p.mujoco_omega_rad_s:.6g} rad/s: {p.error_pct:+.3f} %, MAC {p.mac:.5f}, "
            f"piezo {p.piezo_force_error_pct:.3f} % (modal truncation "
            f"{p.piezo_force_truncation_pct:.3f} %)"
        )
    return result


# -- the three wings ------------------------------------------------------------------------


def test_coupled_wing_has_coupled_modes(full):
    """The test wing is meant to couple bending and torsion: ≥ 3 of its 5 modes coupled."""
    if full.wing != "coupled_stepped_wing":
        assert all(p.kind in ("bending", "torsion") for p in full.modes)
        return
    kinds = [p.kind for p in full.modes]
    print("kinds:", kinds, [round(p.bending_energy_fraction, 3) for p in full.modes])
    assert kinds.count("coupled") >= 3


def test_frequencies_and_mac_at_32_segments(full):
    errors = [abs(p.error_pct) for p in full.modes]
    macs = [p.mac for p in full.modes]
    print(f"{full.wing}: max |error| {max(errors):.3f} %, min MAC {min(macs):.6f}")
    assert len(full.modes) == 5
    assert len({p.mujoco_index for p in full.modes}) == 5  # one partner each
    assert max(errors) < TOL.frequency_pct
    assert min(macs) > TOL.mac_min


def test_modal_reference_is_converged_in_frequency(full):
    """20 + 20 modes against the fine model: under half the 0.5 % tolerance, so that the
    modal model's own error cannot make (or hide) a failure."""
    trunc = max(abs(p.modal_truncation_pct) for p in full.modes)
    print(f"{full.wing}: 20+20 vs fine frequencies, max {trunc:.4f} %")
    assert trunc < 0.5 * TOL.frequency_pct


def test_piezo_forces_at_32_segments(full):
    """Per-volt generalized forces on the fine model's modes; the modal model's own
    truncation (fine vs half) must be below the tolerance for the check to mean anything."""
    err = full.piezo_force_max_error_pct
    trunc = max(p.piezo_force_truncation_pct for p in full.modes)
    print(f"{full.wing}: piezo force error {err:.3f} %, modal truncation {trunc:.3f} %")
    assert trunc < 0.5 * TOL.piezo_force_pct
    assert err < TOL.piezo_force_pct


def test_static_tip_at_32_segments(full):
    for key, v in full.static.items():
        trunc = v["modal_truncation_pct"]
        print(f"{full.wing} {key}: {v['error_pct']:+.4f} % (modal truncation {trunc:.4f} %)")
        assert trunc < 0.5 * TOL.static_pct
    assert full.static_tip_error_pct < TOL.static_pct


def test_response_at_32_segments(full):
    r = full.response
    print(f"{full.wing}: NRMSE {full.response_nrmse}, {r['integrator']} dt {r['dt_s']} s")
    assert r["duration_s"] >= 5 * r["first_period_s"]
    assert r["max_time_offset_s"] < 0.01 * r["dt_s"]
    assert full.response_nrmse["tip_w"] < TOL.response_nrmse
    assert full.response_nrmse["tip_theta"] < TOL.response_nrmse


def test_integrator_adds_negligible_damping_and_phase(full):
    """Euler at the model's step: |Δζ| < 1 % of each mode's ζ, and the phase φ its frequency
    shift accumulates while a mode lives costs at most a quarter of the response tolerance
    (a sinusoid off by φ has NRMSE φ/(2√2))."""
    phase_limit = 0.25 * TOL.response_nrmse * 2 * math.sqrt(2)
    for p in full.modes:
        print(
            f"{full.wing} mode {p.modal_index}: Δζ {p.integrator_damping_ratio:.2e} of "
            f"{p.mujoco_damping_ratio:.4f}, Δω_d {p.integrator_omega_shift_pct:+.2e} %, "
            f"phase {p.integrator_phase_error_rad:.2e} rad"
        )
        assert abs(p.integrator_damping_ratio) < 0.01 * p.mujoco_damping_ratio
        assert p.integrator_phase_error_rad < phase_limit


@pytest.mark.parametrize("name", list(WING_FILES))
def test_frequencies_at_16_segments(name):
    result = compare(load_wing(WING_FILES[name]), CompareOptions(segments=16, items=("modes",)))
    errors = [round(p.error_pct, 3) for p in result.modes]
    print(f"\n{name} (16 segments): errors % {errors}")
    assert max(abs(e) for e in errors) < 1.0
    assert result.passed, result.failures


# -- helpers against closed forms -----------------------------------------------------------


def test_mujoco_static_tip_is_the_midpoint_rule():
    """Uniform cantilever, hinges at cell midpoints: w/F = (L³/3 − L ds²/12)/EI (midpoint
    rule of ∫(L − s)² ds / EI), θ/T = L/GJ exactly."""
    wing = wing_from_dict(uniform_wing_dict())
    s = wing.structure.sections[0]
    L, n = wing.span_m, 16
    w, theta = mujoco_static_tip(build_wing(wing, n))
    ds = L / n
    assert w == pytest.approx((L**3 / 3 - L * ds**2 / 12) / s.ei_flap_nm2, rel=1e-9)
    assert theta == pytest.approx(L / s.gj_nm2, rel=1e-9)


def test_fine_model_tip_twist_is_the_truncated_series():
    """Uniform shaft, N torsion shapes: θ/T = Σ_{j≤N} 8L/((2j−1)² π² GJ) (the modal tip
    twist converges as ~0.2/N, the reason for the fine model); with 2N quadrature points
    per piece the 200-shape model reproduces the series to round-off."""
    wing = wing_from_dict(uniform_wing_dict())
    gj, L, n = wing.structure.sections[0].gj_nm2, wing.span_m, 200
    series = sum(8 * L / ((2 * j - 1) ** 2 * math.pi**2 * gj) for j in range(1, n + 1))
    theta = fine_modal_model(wing, 2, n).static_tip(0.0, 1.0)[1]
    deficit = 1 - theta / (L / gj)
    print(f"\n200 shapes: {theta:.12g} vs series {series:.12g}; deficit {100 * deficit:.3f} %")
    assert theta == pytest.approx(series, rel=1e-9)
    assert deficit == pytest.approx(8 / math.pi**2 / (4 * n), rel=0.01)  # Σ_{j>N} ≈ 1/(4N)


def test_piezo_forces_exact_when_patch_ends_are_on_cell_edges():
    """Patches over whole hinge cells: (H v)ᵀ τ telescopes to vᵀ E_u exactly."""
    d = uniform_wing_dict()
    d["patches"] = {
        "count": 2,
        "length_m": 2.0,
        "width_m": 0.05,
        "thickness_m": 0.0025,
        "angle_deg": 30.0,
        "youngs_modulus_pa": 63e9,
        "shear_modulus_pa": 26e9,
        "d31_m_v": -190e-12,
        "max_field_v_m": 600e3,
        "first_start_m": 2.0,
        "pitch_m": 4.0,
        "spanwise_extent": "length",
    }
    opts = CompareOptions(
        segments=16, fine_bending_modes=20, fine_torsion_modes=20, items=("modes", "piezo")
    )
    result = compare(wing_from_dict(d), opts)
    print(f"\npiezo error with aligned patches: {result.piezo_force_max_error_pct:.2e} %")
    assert result.piezo_force_max_error_pct < 1e-8


def test_projection_recovers_natural_mode_coordinates():
    wing = load_wing(WING_FILES["coupled_stepped_wing"])
    wm = build_wing(wing, 16)
    modal = ModalModel(wing, 20, 20)  # 40 shapes > 32 hinges: assumed-shape LSQ underdetermined
    V = np.column_stack([m.vector for m in modal.modes[:16]])
    eta = np.random.default_rng(7).normal(size=(16, 3))
    q = project_on_natural_modes(wm, modal, hinge_matrix(wm, modal) @ V @ eta, 16)
    assert np.allclose(q, V @ eta, rtol=0, atol=1e-9 * np.abs(V @ eta).max())


def test_integrator_frequency_shift_is_symplectic_euler():
    """Undamped chain, Euler near its stability limit: ω_d = (2/h) asin(ω h/2) exactly,
    and no numerical damping."""
    wing = wing_from_dict(uniform_wing_dict(damping_ratio=0.0))
    wm = build_wing(wing, 16)
    modal = ModalModel(wing, 8, 8)
    pairs = pair_modes(wm, modal, select_modes(modal, 3, 2))
    h = 0.9 * stability_limit_s(wm.model, "euler")
    integrator_accounting(wm, pairs, h)
    for p in pairs:
        x = p.mujoco_omega_rad_s * h
        expected = 100 * (2 / x * math.asin(x / 2) - 1)
        shift = p.integrator_omega_shift_pct
        print(f"mode {p.modal_index}: shift {shift:.6f} % vs {expected:.6f} %")
        assert p.integrator_omega_shift_pct == pytest.approx(expected, rel=1e-3)
        assert abs(p.integrator_damping_ratio) < 1e-6


def test_nrmse_of_a_scaled_sine():
    """y = (1 + δ) sin over whole periods: RMS error δ/√2, range 2 → δ/(2√2)."""
    t = np.linspace(0.0, 4 * np.pi, 40001)
    assert nrmse(1.03 * np.sin(t), np.sin(t)) == pytest.approx(0.03 / (2 * math.sqrt(2)), rel=1e-4)
    with pytest.raises(ArgumentError):
        nrmse(t, np.zeros_like(t))


def test_response_load_releases_between_steps():
    wing = load_wing(WING_FILES["thesis_uav_wing"])
    modal = ModalModel(wing, 6, 6)
    dt = 2e-4
    load = response_load(modal, CompareOptions(), dt)
    k = load.hold_s / dt - 0.5
    half_period = math.pi / modal.modes[0].omega_rad_s
    assert k == pytest.approx(round(k), abs=1e-9)
    assert abs(load.hold_s - half_period) <= dt
    w, _ = modal.static_tip(load.force_n, 0.0)
    _, th = modal.static_tip(0.0, load.torque_nm)
    assert w == pytest.approx(1e-3 * wing.span_m, rel=1e-12)
    assert th == pytest.approx(1e-3, rel=1e-12)


def test_bad_options_raise_argument_error():
    for bad in (
        {"segments": 1},
        {"fine_torsion_modes": 3},
        {"dt_s": -1.0},
        {"items": ("x",)},
        {"twist_rad": float("nan")},
    ):
        with pytest.raises(ArgumentError):
            CompareOptions(**bad)
    with pytest.raises(ArgumentError, match="stability limit"):
        compare(load_wing(WING_FILES["thesis_uav_wing"]), CompareOptions(segments=16, dt_s=1.0))


def test_cli_json_and_exit_code():
    out = io.StringIO()
    argv = [
        "compare",
        str(WING_FILES["thesis_beam"]),
        "--segments",
        "16",
        "--json",
        "--skip",
        "response",
    ]
    with contextlib.redirect_stdout(out):
        code = cli.main(argv)
    data = json.loads(out.getvalue())
    assert data["wing"] == "thesis_beam" and data["segments"] == 16
    assert {"kind", "modal_omega_rad_s", "mujoco_omega_rad_s", "error_pct", "mac"} <= set(
        data["modes"][0]
    )
    assert data["pass"] is True and code == 0
    assert data["response_nrmse"] == {}
    assert max(abs(m["error_pct"]) for m in data["modes"]) < 1.0


def _undamped_hale() -> dict:
    """The structure of the Patil HALE wing (conftest's uniform wing), undamped."""
    d = uniform_wing_dict(damping_ratio=0.0)
    d.pop("model")
    d["name"] = "hale_undamped"
    return d


@pytest.mark.parametrize("which", ["goland", "undamped_hale"])
def test_compare_passes_on_goland_and_an_undamped_hale_wing_at_32_segments(which) -> None:
    """Issue 16 items 11-12: the Goland wing (its mode 9 near 978 rad/s, far above the
    band a flutter analysis uses, is no longer compared; pairing is one-to-one) and an
    undamped uniform HALE wing (its twist judged over 5 torsion periods, not 75)."""
    from avc_mj.config.wing import wing_from_dict

    wing = (
        load_wing(WINGS / "goland_wing.toml")
        if which == "goland"
        else wing_from_dict(_undamped_hale())
    )
    result = compare(wing, CompareOptions(segments=32, items=("modes", "static", "response")))
    assert result.failures == [], result.failures
    assert all(abs(p.error_pct) < 0.5 for p in result.modes)
    assert max(result.response_nrmse.values()) < 0.03
