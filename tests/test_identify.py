"""Identification from records (issue 15): ERA / SSI modes, order rule, noise, feedback structure.

Every number is checked against an independent reference: a closed-form signal, a direct SVD,
the run's linear model (summary.json), a converged sampled linear model, or MuJoCo's own
linearisation. The MuJoCo records are made once per module by ``avc-mj run`` on small scenario
files written into a temporary directory (they point at the shipped wing files).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
from conftest import WINGS

from avc_mj.analysis import identify as idt
from avc_mj.analysis import identify_io as idio
from avc_mj.analysis.feedback_structure import feedback_structure, structure_from_record
from avc_mj.analysis.metrics import HankelRealization
from avc_mj.cli import identify as cli_identify
from avc_mj.cli.main import main as avc_main
from avc_mj.core.errors import ArgumentError

SEED = 20240615
REPO_SCENARIOS = WINGS.parent

BEAM_SCENARIO = f"""
name = "ident_beam"
description = "thesis beam tip impact: free, rate feedback, PPF, piezo damping (test records)"
wing = "{(WINGS / "thesis_beam.toml").as_posix()}"
duration_s = 0.05
seed = 0
[model]
segments = 16
[load]
force_n = 20.0
torque_nm = 0.4
hold_s = 0.01
[design]
bending_modes = 2
torsion_modes = 2
[outputs]
sample_period_s = 1.0e-5
frame_period_s = 0.01
plots = false
[[variants]]
name = "free"
[[variants]]
name = "rate_feedback"
controller = "rate_feedback"
period_s = 5.0e-5
gain_v_s_per_rad = 60.0
[[variants]]
name = "ppf"
controller = "ppf"
period_s = 5.0e-5
[variants.ppf]
target_modes = [0]
gain_fractions = [0.2]
zeta_f = 0.3
[[variants]]
name = "piezo_damping"
controller = "piezo_damping"
period_s = 5.0e-5
psi = 20.0
"""

# The UAV in Dryden turbulence: sigma 0.1 m/s keeps the tip deflection ~10 cm (the shipped
# sigma = 1 m/s bends the 16 m wing by up to 0.8 m, where MuJoCo's geometric nonlinearity
# shifts the torsion frequency by 0.8 %); 8 segments and 60 s keep the run at ~5 s.
UAV_SCENARIO = f"""
name = "ident_uav"
description = "thesis UAV wing, Dryden turbulence, open loop (test record)"
wing = "{(WINGS / "thesis_uav_wing.toml").as_posix()}"
duration_s = 60.0
seed = 1
[model]
segments = 8
[flight]
aero = true
[gust]
type = "dryden_vertical"
sigma_m_s = 0.1
scale_length_m = 533.4
dt_s = 0.01
spanwise = "uniform"
[design]
bending_modes = 4               # at 25 m/s the 2 + 2 model's torsion is 2.4 % above the
torsion_modes = 8               # converged one (28.69 vs 28.01 rad/s); 4 + 8: 28.15
aero = true
[outputs]
sample_period_s = 0.005
frame_period_s = 1.0
plots = false
[[variants]]
name = "open_loop"
"""


def _run(tmp: Path, name: str, text: str) -> Path:
    path = tmp / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp / name
    code = avc_main(["run", str(path), "--out", str(out), "--no-rerun", "--quiet"])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def beam_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("ident"), "beam", BEAM_SCENARIO)


@pytest.fixture(scope="module")
def uav_run(tmp_path_factory) -> Path:
    return _run(tmp_path_factory.mktemp("ident"), "uav", UAV_SCENARIO)


def _identify(run: Path, variant: str, **cli) -> dict:
    summary, arrays = cli_identify.load_run(run)
    if cli.get("snr_db") is not None:
        arrays = idt.add_measurement_noise(arrays, cli["snr_db"], cli.get("seed", 0))
    result, _ = cli_identify.identify_run_variant(summary, arrays, variant)
    return result


def _first(result: dict, kind: str) -> dict:
    row = idt.first_of_kind(result["modes"], kind)
    assert row is not None, f"no {kind} mode identified in {result['variant']}"
    return row


def _decay(t, omega, zeta, amp, phase):
    wd = omega * math.sqrt(1.0 - zeta**2)
    return amp * np.exp(-zeta * omega * t) * np.cos(wd * t + phase)


# ---- the numerical core against closed forms and a second method ------------------------


def test_gram_route_realisation_equals_direct_svd():
    """HankelRealization (eigh of H Hᵀ) against the textbook ERA with scipy's SVD of H."""
    rng = np.random.default_rng(SEED)
    t = np.arange(3000) * 1e-3
    y = np.column_stack(
        [
            _decay(t, 30.0, 0.02, 1.0, 0.3) + _decay(t, 170.0, 0.05, 0.4, 1.0),
            _decay(t, 30.0, 0.02, -0.5, 0.3) + _decay(t, 170.0, 0.05, 0.9, 1.0),
        ]
    )
    y += 1e-3 * rng.standard_normal(y.shape)
    markov = y[:, :, None]
    h0, h1 = idt.block_hankel(markov, 100)
    hr = HankelRealization.from_hankel(h0, h1, 2, 1)
    u, s, vh = scipy.linalg.svd(h0, full_matrices=False)
    np.testing.assert_allclose(hr.singular_values[:8], s[:8], rtol=1e-9)
    for order in (4, 8):
        a_gram, _, _ = hr.system(order)
        root = np.sqrt(s[:order])
        a_svd = (u[:, :order].T @ h1 @ vh[:order].T) / np.outer(root, root)
        lam_g = np.sort_complex(np.linalg.eigvals(a_gram))
        lam_s = np.sort_complex(np.linalg.eigvals(a_svd))
        print(f"order {order}: max |lambda_gram - lambda_svd| = {np.max(abs(lam_g - lam_s)):.2e}")
        np.testing.assert_allclose(lam_g, lam_s, rtol=1e-8, atol=1e-10)


def test_order_rule_and_free_decay_identification_closed_form():
    """Two exact damped sinusoids in three channels: the Hankel matrix has rank 4, the rule
    (1 % Frobenius residual) selects 4, and ERA returns both modes exactly."""
    t = np.arange(4000) * 2e-4
    modes = [(300.0, 0.01), (2100.0, 0.03)]
    shapes = np.array([[1.0, 0.2], [0.05, 1.0], [0.7, -0.4]])
    y = np.column_stack(
        [
            sum(shapes[c, i] * _decay(t, w, z, 1.0, 0.5 * i) for i, (w, z) in enumerate(modes))
            for c in range(3)
        ]
    )
    ident = idt.identify_free_decay(t, y, channels=["tip_w_m", "tip_theta_rad", "s"])
    assert ident.selected_order == 4
    found = sorted((m.omega_rad_s, m.damping_ratio) for m in ident.modes)
    print("ERA on the closed-form decay:", found)
    assert len(found) == 2
    for (w, z), (w_id, z_id) in zip(modes, found, strict=True):
        assert abs(w_id - w) / w < 1e-6 and abs(z_id - z) / z < 1e-4
    kinds = [ident.kind(m, 1.0) for m in sorted(ident.modes, key=lambda m: m.omega_rad_s)]
    assert kinds == ["bending", "torsion"]


def test_ssi_on_white_noise_response_of_known_system():
    """Covariance SSI on a 2-mode system driven by white noise (scipy dlsim, exact
    discretisation): 200 000 samples, 1250 / 5000 periods, so the statistical error in
    omega is ~0.1 % and in zeta a few % (1/sqrt(zeta omega T) ~ 3 % for the slow mode)."""
    dt = 0.005
    omega = np.array([6.0, 25.0])
    zeta = np.array([0.02, 0.05])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.diag(omega**2), -np.diag(2 * zeta * omega)]])
    b = np.array([[0.0], [0.0], [1.0], [1.0]])
    c = np.array([[1.0, 0.5, 0.0, 0.0], [0.3, -1.0, 0.0, 0.0]])
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, np.zeros((2, 1))), dt, "zoh")
    rng = np.random.default_rng(SEED)
    u = rng.standard_normal((200_000, 1))
    _, y, _ = scipy.signal.dlsim((ad, bd, cd, dd, dt), u)
    t = np.arange(u.shape[0]) * dt
    ident = idt.identify_output_only(t, y, difference=False)
    found = sorted((m.omega_rad_s, m.damping_ratio) for m in ident.modes)
    print("SSI on white-noise response:", found)
    for w, z in zip(omega, zeta, strict=True):
        w_id, z_id = min(found, key=lambda p: abs(p[0] - w))
        assert abs(w_id - w) / w < 0.01 and abs(z_id - z) / z < 0.15


# ---- noise --------------------------------------------------------------------------------


def test_measurement_noise_snr_seed_and_untouched_signals():
    rng = np.random.default_rng(SEED)
    n = 200_000
    arrays = {
        "v/t_s": np.arange(n) * 1e-3,
        "v/sensor": np.column_stack([np.sin(np.arange(n) * 0.01), 3.0 * rng.standard_normal(n)]),
        "v/tip_w_m": 1e-3 * np.cos(np.arange(n) * 0.003),
        "v/voltage_v": rng.standard_normal(n),
    }
    for snr in (40.0, 20.0):
        noisy = idt.add_measurement_noise(arrays, snr, seed=7)
        for key in ("v/sensor", "v/tip_w_m"):
            x, z = np.reshape(arrays[key], (n, -1)), np.reshape(noisy[key], (n, -1))
            measured = 10.0 * np.log10(x.var(axis=0) / (z - x).var(axis=0))
            print(f"{key} at {snr} dB: measured {measured}")
            # the noise variance estimate from n samples has a relative error ~sqrt(2/n)
            assert np.all(np.abs(measured - snr) < 0.05)
        assert noisy["v/voltage_v"] is arrays["v/voltage_v"]
        assert noisy["v/t_s"] is arrays["v/t_s"]
    again = idt.add_measurement_noise(arrays, 20.0, seed=7)
    alone = idt.add_measurement_noise({"v/tip_w_m": arrays["v/tip_w_m"]}, 20.0, seed=7)
    np.testing.assert_array_equal(again["v/tip_w_m"], alone["v/tip_w_m"])
    other = idt.add_measurement_noise(arrays, 20.0, seed=8)
    assert not np.array_equal(other["v/tip_w_m"], again["v/tip_w_m"])
    for bad in (math.nan, math.inf, "20"):
        with pytest.raises(ArgumentError):
            idt.add_measurement_noise(arrays, bad, seed=1)
    with pytest.raises(ArgumentError):
        idt.add_measurement_noise(arrays, 20.0, seed=-1)


# ---- feedback structure: closed forms ---------------------------------------------------


def test_structure_closed_form_laws():
    """V = -g s' (exact derivative) is rate feedback, V = -k s displacement feedback; the
    command is held over 5 samples like the simulator's zero-order hold."""
    t = np.arange(20_000) * 1e-5
    s = 1e-4 * (np.sin(900.0 * t) * np.exp(-5.0 * t) + 0.3 * np.sin(6900.0 * t + 1.0) + 0.5)
    ds = np.gradient(s, t, edge_order=2)
    hold = (np.arange(t.size) // 5) * 5
    for law, v in (("rate", -60.0 * ds[hold]), ("displacement", -2e6 * s[hold])):
        res = feedback_structure(t, v, {"sensor": s})
        print(law, res.verdict, res.scores)
        assert res.verdict == law
        assert res.scores[law] < 0.02
        assert res.period_s == pytest.approx(5e-5)


# ---- MuJoCo records: the numbers the issue asks for --------------------------------------


def test_beam_impact_free_and_controlled_match_linear_model(beam_run):
    """First bending and first torsion within 1 % (omega) and 10 % (zeta) of the run's
    linear model (summary.json), free and controlled (piezo damping, 505 V: linear; PPF,
    whose summary model is its loop on the converged plant, ``closed_loop_converged``)."""
    for variant in ("free", "piezo_damping", "ppf"):
        result = _identify(beam_run, variant)
        assert result["method"] == "era"
        for kind in ("bending", "torsion"):
            row = _first(result, kind)
            print(
                f"{variant} {kind}: omega {row['omega_rad_s']:.2f} (model "
                f"{row['model_omega_rad_s']:.2f}, {100 * row['omega_rel_diff']:+.2f} %), zeta "
                f"{row['damping_ratio']:.4f} (model {row['model_damping_ratio']:.4f}, "
                f"{100 * row['damping_rel_diff']:+.1f} %)"
            )
            assert abs(row["omega_rel_diff"]) < 0.01
            assert abs(row["damping_rel_diff"]) < 0.10


def _ppf_reference_eigs(scenario: Path, modes: int) -> np.ndarray:
    """Sampled closed loop of the run's PPF controller (designed on 2 + 2 modes, as in the
    run) on a plant with ``modes`` + ``modes`` assumed modes, written out here from the
    controller's matrices (the library's ``sampled_closed_loop_eigs_on`` is checked)."""
    from avc_mj.controllers.base import parse_modal_plant, zoh
    from avc_mj.modal.model import ModalModel
    from avc_mj.runs.control_setup import make_controller
    from avc_mj.runs.scenario import load_scenario

    sc = load_scenario(scenario)
    var = next(v for v in sc.variants if v.name == "ppf")
    wing = sc.wing_for(var)
    design = ModalModel(wing, sc.design_bending_modes, sc.design_torsion_modes)
    ctrl = make_controller(var.controller, design, design.state_space())
    fine = parse_modal_plant(ModalModel(wing, modes, modes).state_space())
    a_d, b_d = zoh(fine.A, fine.B_v, ctrl.period_s)
    c_s, d_s = fine.sensors()
    sel = np.eye(ctrl.sensor_to_mode.shape[0])[ctrl.targets, :]
    b_f = ctrl.B_fd @ sel @ ctrl.sensor_to_mode
    v_of_z = ctrl.g_map @ ctrl.C_f
    a_cl = np.block([[a_d, b_d @ v_of_z], [b_f @ c_s, ctrl.A_fd + b_f @ d_s @ v_of_z]])
    return np.log(np.linalg.eigvals(a_cl).astype(complex)) / ctrl.period_s


def test_beam_ppf_summary_model_is_the_converged_closed_loop(beam_run):
    """The PPF summary's ``closed_loop_converged`` (24 + 24 modes) equals the loop written
    out here at 24 + 24 modes to 1e-9 and is nearly converged: the collocated loop converges
    slowly (the patch-end couples' residual flexibility), 16 -> 24 modes moves its poles by
    at most 0.22 % (bound 0.3 %), while the 2 + 2 design model's first closed-loop bending
    pole is 5 % away in the complex plane (3.7 % in omega, 12 % in zeta)."""
    from avc_mj.analysis.identify import model_eigenvalues

    summary = json.loads((beam_run / "summary.json").read_text())
    lib = model_eigenvalues(summary["variants"]["ppf"], "closed_loop_converged")
    design = model_eigenvalues(summary["variants"]["ppf"], "closed_loop")
    ref24 = _ppf_reference_eigs(beam_run.parent / "beam.toml", 24)
    ref16 = _ppf_reference_eigs(beam_run.parent / "beam.toml", 16)
    for z in sorted(lib[lib.imag > 0.0], key=abs)[:2]:  # first bending, first torsion
        assert np.min(np.abs(ref24 - z)) < 1e-9 * abs(z)
        print(f"24 vs 16 modes: {np.min(np.abs(ref16 - z)) / abs(z):.2e}")
        assert np.min(np.abs(ref16 - z)) < 3e-3 * abs(z)
    first_bending = min(lib[lib.imag > 0.0], key=abs)
    d_design = np.min(np.abs(design - first_bending)) / abs(first_bending)
    print(f"design-model gap at the first bending pole: {100 * d_design:.2f} %")
    assert d_design > 0.01  # the design model is not the converged one: the test can fail


@pytest.mark.parametrize("snr_db", [40.0, 20.0])
def test_feedback_structure_rate_feedback_and_ppf(beam_run, snr_db):
    """The seed note's test on the beam: rate feedback -> "rate", PPF -> "displacement"."""
    _, arrays = cli_identify.load_run(beam_run)
    noisy = idt.add_measurement_noise(arrays, snr_db, seed=SEED)
    for variant, expected in (("rate_feedback", "rate"), ("ppf", "displacement")):
        res = structure_from_record(noisy, variant)
        scores = ", ".join(f"{k} {v:.4f}" for k, v in res.scores.items())
        print(f"{snr_db:.0f} dB {variant}: {res.verdict} ({scores})")
        assert res.verdict == expected
        other = "displacement" if expected == "rate" else "rate"
        assert res.scores[other] > 2.0 * res.scores[expected]


def test_uav_dryden_torsion_against_both_models(uav_run):
    """SSI on the MuJoCo turbulence record at the wing's cruise (25 m/s, unsteady theory):
    first torsion within 3 % of the run's 4 + 8 design model (the issue's bound) and within
    1.5 % of MuJoCo's own linearisation (8 segments), the independent reference: the
    statistical error of omega from 60 s is about sqrt(zeta / (omega T)) = sqrt(0.053 /
    (28 * 60)) ~ 0.6 %. zeta is printed, not checked (its statistical error is
    ~1/sqrt(zeta omega T) ~ 25 %)."""
    from avc_mj.analysis.stability import mujoco_eigs
    from avc_mj.config.wing import load_wing

    result = _identify(uav_run, "open_loop")
    assert result["method"] == "ssi"
    row = _first(result, "torsion")
    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    lam = mujoco_eigs(wing, wing.aero.speed_m_s, segments=8)
    lam = lam[lam.imag > 0.0]
    mj = lam[np.argmin(np.abs(np.abs(lam) - row["omega_rad_s"]))]
    d_mj = (row["omega_rad_s"] - abs(mj)) / abs(mj)
    print(
        f"UAV torsion: omega {row['omega_rad_s']:.3f} zeta {row['damping_ratio']:.4f}; model "
        f"{row['model_omega_rad_s']:.3f}/{row['model_damping_ratio']:.4f} "
        f"({100 * row['omega_rel_diff']:+.2f} %, {100 * row['damping_rel_diff']:+.1f} %); MuJoCo "
        f"linearisation {abs(mj):.3f}/{-mj.real / abs(mj):.4f} ({100 * d_mj:+.2f} %)"
    )
    assert abs(row["omega_rel_diff"]) < 0.03
    assert abs(d_mj) < 0.015


@pytest.mark.xfail(
    strict=True,
    reason="output-only limit: at 25 m/s (unsteady) the UAV's first bending mode is "
    "aerodynamically damped to zeta = 0.78 (11.1 rad/s); 60 s of output-only turbulence "
    "data do not give a stable estimate of it. With the gust measured (identify --input "
    "gust_w_m_s, OKID/ERA) it is identified: test_uav_dryden_bending_and_torsion_with_"
    "measured_gust (docs/identification.md, 'What falls short')",
)
def test_uav_dryden_first_bending_from_output_only_record(uav_run):
    row = idt.first_of_kind(_identify(uav_run, "open_loop")["modes"], "bending")
    assert row is not None and row["model_omega_rad_s"] is not None
    ref = row["model_omega_rad_s"]
    assert abs(row["omega_rad_s"] - ref) / ref < 0.03 and row["damping_ratio"] > 0.5


def _mujoco_pole(omega: float) -> complex:
    """MuJoCo's own linearisation of the test wing (8 segments, 25 m/s): the pole nearest
    in omega."""
    from avc_mj.analysis.stability import mujoco_eigs
    from avc_mj.config.wing import load_wing

    wing = load_wing(WINGS / "thesis_uav_wing.toml")
    lam = mujoco_eigs(wing, wing.aero.speed_m_s, segments=8)
    lam = lam[lam.imag > 0.0]
    return complex(lam[np.argmin(np.abs(np.abs(lam) - omega))])


def _check_with_gust(result: dict, label: str) -> list[tuple[str, float, float]]:
    """Print first bending / torsion against both models; return the relative differences
    (model omega, model zeta, MuJoCo omega, MuJoCo zeta) per kind."""
    out = []
    for kind in ("bending", "torsion"):
        row = _first(result, kind)
        mj = _mujoco_pole(row["omega_rad_s"])
        w_mj, z_mj = abs(mj), -mj.real / abs(mj)
        d_w, d_z = (row["omega_rad_s"] - w_mj) / w_mj, (row["damping_ratio"] - z_mj) / z_mj
        print(
            f"{label} {kind}: omega {row['omega_rad_s']:.3f} zeta {row['damping_ratio']:.4f}; "
            f"model {row['model_omega_rad_s']:.3f}/{row['model_damping_ratio']:.4f} "
            f"({100 * row['omega_rel_diff']:+.2f} %, {100 * row['damping_rel_diff']:+.1f} %); "
            f"MuJoCo linearisation {w_mj:.3f}/{z_mj:.4f} ({100 * d_w:+.2f} %, {100 * d_z:+.1f} %)"
        )
        out.append((kind, row["omega_rel_diff"], row["damping_rel_diff"], d_w, d_z))
    return out


def test_identify_with_input_closed_form_two_modes():
    """OKID/ERA on a known 2-mode system (5 rad/s zeta 0.8, 20 rad/s zeta 0.05; exact ZOH)
    driven by low-passed noise (first order, corner 0.5 rad/s: like a Dryden gust, 1/omega^2
    above it). Deterministic data: the poles come back to 1e-4 (omega) and 1e-3 (zeta)."""
    dt = 0.01
    omega, zeta = np.array([5.0, 20.0]), np.array([0.8, 0.05])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.diag(omega**2), -np.diag(2 * zeta * omega)]])
    b = np.array([[0.0], [0.0], [1.0], [0.7]])
    c = np.array([[1.0, 0.4, 0.0, 0.0], [-0.3, 1.0, 0.0, 0.0]])
    sys_d = scipy.signal.cont2discrete((a, b, c, np.zeros((2, 1))), dt, "zoh")
    rng = np.random.default_rng(SEED)
    n = 20_000
    corner = 0.5
    u = scipy.signal.lfilter(
        [1.0 - math.exp(-corner * dt)], [1.0, -math.exp(-corner * dt)], rng.standard_normal(n)
    )
    _, y, _ = scipy.signal.dlsim((*sys_d[:4], dt), u[:, None])
    ident = idio.identify_with_input(np.arange(n) * dt, y, u, input_name="gust")
    assert ident.method == "okid" and ident.input == "gust"
    found = sorted((m.omega_rad_s, m.damping_ratio) for m in ident.modes)
    print("OKID on the closed-form system:", found)
    assert len(found) == 2
    for (w, z), (w_id, z_id) in zip(zip(omega, zeta, strict=True), found, strict=True):
        assert abs(w_id - w) / w < 1e-4 and abs(z_id - z) / z < 1e-3


def test_uav_dryden_bending_and_torsion_with_measured_gust(uav_run):
    """OKID/ERA with the recorded gust as the measured input (a gust probe), MuJoCo record,
    open loop: first bending (zeta 0.78) and first torsion within the issue's 3 % / 25 % of
    the run's 4 + 8 design model and of MuJoCo's own linearisation (8 segments)."""
    summary, arrays = cli_identify.load_run(uav_run)
    result, _ = cli_identify.identify_run_variant(summary, arrays, "open_loop", "gust_w_m_s")
    assert result["method"] == "okid" and result["input"] == "gust_w_m_s"
    for kind, d_w, d_z, d_w_mj, d_z_mj in _check_with_gust(result, "UAV, gust measured"):
        assert abs(d_w) < 0.03 and abs(d_z) < 0.25, kind
        assert abs(d_w_mj) < 0.03 and abs(d_z_mj) < 0.25, kind


@pytest.mark.xfail(
    strict=True,
    reason="shortfall: with 40 dB white noise on the outputs and the gust, the once-"
    "differenced 0.005 s outputs are noise-dominated (the ARX fit leaves ~70 % of their "
    "variance), and OKID/ERA no longer finds the zeta 0.78 bending mode "
    "(docs/identification.md, 'What falls short')",
)
def test_uav_dryden_with_measured_gust_at_40_db(uav_run):
    summary, arrays = cli_identify.load_run(uav_run)
    signals = idt.DEFAULT_NOISY_SIGNALS + ("gust_w_m_s",)
    noisy = idt.add_measurement_noise(arrays, 40.0, SEED, signals)
    result, _ = cli_identify.identify_run_variant(summary, noisy, "open_loop", "gust_w_m_s")
    for _, d_w, d_z, d_w_mj, d_z_mj in _check_with_gust(result, "UAV 40 dB, gust measured"):
        assert abs(d_w) < 0.03 and abs(d_z) < 0.25
        assert abs(d_w_mj) < 0.03 and abs(d_z_mj) < 0.25


def test_uav_modal_record_ssi_within_issue_bounds():
    """The method on exactly linear data: the run's own 2 + 2-mode aeroelastic UAV model
    (modal simulator, exact ZOH) in Dryden turbulence for 600 s. First torsion and second
    bending within 3 % / 25 % (over ten 600-1200 s records zeta_torsion scattered by
    -19 % ... +9 %, omega by < 0.1 %)."""
    import dataclasses

    from avc_mj.core.files import records_to_arrays
    from avc_mj.modal.aero import aeroelastic_state_space
    from avc_mj.modal.model import ModalModel
    from avc_mj.modal.sim import simulate_state_space
    from avc_mj.runs.scenario import build_gust, load_scenario

    sc = load_scenario(REPO_SCENARIOS / "uav_dryden.toml")
    sc = dataclasses.replace(sc, duration_s=600.0)
    wing = sc.wing_for(sc.variants[0])
    plant = aeroelastic_state_space(ModalModel(wing, 2, 2), wing.aero, sc.spanwise)
    rec = simulate_state_space(plant, 600.0, 0.005, name="modal", gust=build_gust(sc, 1))
    ident = idt.identify_variant(records_to_arrays([rec]), "modal")
    rows = idt.modes_table(ident, np.linalg.eigvals(np.asarray(plant.A)), 0.5)
    for r in rows:
        if r["model_omega_rad_s"] is not None:
            print(
                f"modal UAV {r['kind']}: {r['omega_rad_s']:.3f}/{r['damping_ratio']:.4f} vs "
                f"{r['model_omega_rad_s']:.3f}/{r['model_damping_ratio']:.4f} "
                f"({100 * r['omega_rel_diff']:+.2f} %, {100 * r['damping_rel_diff']:+.1f} %)"
            )
    torsion = idt.first_of_kind(rows, "torsion")
    bending2 = min(
        (r for r in rows if r["kind"] == "bending" and r["omega_rad_s"] > 10.0),
        key=lambda r: r["omega_rad_s"],
    )
    for row in (torsion, bending2):
        assert abs(row["omega_rel_diff"]) < 0.03 and abs(row["damping_rel_diff"]) < 0.25


# ---- the command ---------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="avc-mj")
    cli_identify.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def _cli(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    return args.func(args)


def test_cli_json_and_plots(beam_run, uav_run, tmp_path, capsys):
    png = tmp_path / "ppf.png"
    code = _cli(
        [
            "identify",
            str(beam_run),
            "--variant",
            "ppf",
            "--json",
            "--plot",
            str(png),
            "--snr-db",
            "40",
            "--seed",
            "3",
        ]
    )
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["variant"] == "ppf" and out["method"] == "era" and out["order"] >= 2
    assert {"omega_rad_s", "damping_ratio", "model_omega_rad_s", "model_damping_ratio", "kind"} <= (
        set(out["modes"][0])
    )
    assert out["structure"]["verdict"] == "displacement"
    assert set(out["structure"]["scores"]) == {"displacement", "rate", "displacement+rate"}
    uav_png = tmp_path / "uav.png"
    assert _cli(["identify", str(uav_run), "--plot", str(uav_png)]) == 0
    text = capsys.readouterr().out
    assert "SSI" in text and "structure" not in text  # open loop: no structure test
    io_png = tmp_path / "uav_io.png"
    argv = ["identify", str(uav_run), "--variant", "open_loop", "--input", "gust_w_m_s"]
    assert _cli([*argv, "--json", "--plot", str(io_png)]) == 0
    io = json.loads(capsys.readouterr().out)
    assert io["method"] == "okid" and io["input"] == "gust_w_m_s" and io["order"] >= 2
    assert io_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for path in (png, uav_png):
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert _cli(["identify", str(beam_run), "--json"]) == 0
    free = json.loads(capsys.readouterr().out)
    assert [r["variant"] for r in free] == ["free", "rate_feedback", "ppf", "piezo_damping"]
    assert "structure" not in free[0] and "structure" in free[1]


def test_cli_bad_arguments(beam_run, tmp_path):
    with pytest.raises(ArgumentError, match="RUN_DIR"):
        _cli(["identify", str(tmp_path)])
    with pytest.raises(ArgumentError, match="--variant"):
        _cli(["identify", str(beam_run), "--variant", "nope"])
    with pytest.raises(ArgumentError, match="--input"):
        _cli(["identify", str(beam_run), "--variant", "free", "--input", "nope"])
    with pytest.raises(ArgumentError, match="observer_order"):
        idio.identify_with_input(np.arange(100.0), np.ones(100), np.ones(100), observer_order=0)
