"""Wing-file validation: clear project errors, never another exception."""

import copy
import math
import os
import tomllib

import numpy as np
import pytest
from conftest import WINGS, uniform_wing_dict
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avc_mj.config.wing import load_wing, rectangle_torsion_constant, wing_from_dict
from avc_mj.core.errors import ConfigError

SHIPPED = sorted(WINGS.glob("*.toml"))
DERANDOMIZE = os.environ.get("AVC_MJ_HYPOTHESIS_SEARCH") is None


def _leaf_paths(d, prefix=()):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaf_paths(v, prefix + (k,))
        else:
            yield prefix + (k,)


def _parsed(path):
    with open(path, "rb") as fh:
        return tomllib.load(fh)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_files_load(path):
    wing = load_wing(path)
    assert wing.name == path.stem


BAD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=True), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


# derandomized: CI runs the same 300 corruptions every time (a failure is reproducible, never
# a flake); AVC_MJ_HYPOTHESIS_SEARCH=1 with --hypothesis-seed=N searches further.
@settings(
    max_examples=300,
    deadline=None,
    derandomize=DERANDOMIZE,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    file_index=st.integers(min_value=0, max_value=len(SHIPPED) - 1),
    which=st.integers(min_value=0, max_value=10**6),
    action=st.sampled_from(["replace", "delete", "add_unknown"]),
    value=BAD_VALUES,
)
def test_random_corruptions_give_project_errors(file_index, which, action, value):
    data = _parsed(SHIPPED[file_index])
    paths = list(_leaf_paths(data))
    path = paths[which % len(paths)]
    target = data
    for k in path[:-1]:
        target = target[k]
    if action == "replace":
        target[path[-1]] = value
    elif action == "delete":
        del target[path[-1]]
    else:
        target[path[-1] + "_x"] = value
    try:
        wing = wing_from_dict(data, source=str(SHIPPED[file_index]))
    except ConfigError as exc:
        assert str(SHIPPED[file_index]) in str(exc)
        assert exc.field
        return
    # accepted: then it must be a physically valid wing
    from avc_mj.modal.model import ModalModel

    m = ModalModel(wing)
    assert np.all(np.isfinite(m.M)) and np.all(np.linalg.eigvalsh(m.M) > 0)


def test_error_names_file_field_value_and_allowed():
    d = uniform_wing_dict(ei_flap_nm2=-1.0)
    with pytest.raises(ConfigError) as err:
        wing_from_dict(d, source="wing.toml")
    e = err.value
    assert (e.file, e.field, e.value) == ("wing.toml", "structure.ei_flap_nm2", -1.0)
    assert ">= 1e-06" in e.allowed and "<= 1e+12" in e.allowed
    assert "wing.toml" in str(e) and "structure.ei_flap_nm2" in str(e)


def test_unknown_key_suggests_nearest():
    d = uniform_wing_dict()
    d["structure"]["span_mm"] = 3.0
    with pytest.raises(ConfigError, match="did you mean 'span_m'"):
        wing_from_dict(d)


@pytest.mark.parametrize(
    "field,value",
    [
        ("cg_chord", 1.5),
        ("elastic_axis_chord", -0.1),
        ("mass_per_length_kg_m", math.nan),
        ("gj_nm2", math.inf),
        ("span_m", "16"),
        ("damping_ratio", True),
    ],
)
def test_ranges_and_types(field, value):
    with pytest.raises(ConfigError) as err:
        wing_from_dict(uniform_wing_dict(**{field: value}))
    assert err.value.field == f"structure.{field}"


def test_cg_offset_must_be_consistent_with_inertia():
    # m e² = 0.75 · 0.4² = 0.12 > 0.1: the mass matrix would not be positive definite
    with pytest.raises(ConfigError, match="m·e²"):
        wing_from_dict(uniform_wing_dict(cg_chord=0.9))


def test_patches_must_lie_inside_the_span(uav_path):
    with pytest.raises(ConfigError, match="inside the span"):
        load_wing(uav_path, overrides={"patches": {"first_start_m": 15.0}})
    with pytest.raises(ConfigError) as err:
        load_wing(uav_path, overrides={"patches": {"angle_deg": 95.0}})
    assert err.value.field == "patches.angle_deg"


def test_material_beam_gives_section_properties(beam_path):
    wing = load_wing(beam_path)
    sec = wing.structure.sections[0]
    w, h = 0.040, 0.005
    assert sec.ei_flap_nm2 == pytest.approx(190e9 * w * h**3 / 12, rel=1e-14)
    assert sec.mass_per_length_kg_m == pytest.approx(76e3 / 9.80665 * w * h, rel=1e-14)
    assert sec.gj_nm2 == pytest.approx(73e9 * rectangle_torsion_constant(w, h), rel=1e-14)


def test_rectangle_torsion_constant_known_values():
    # square: J = 0.1406 a⁴ (Roark's Formulas, Table 10.7, case 4), thin strip: a b³/3
    assert rectangle_torsion_constant(1.0, 1.0) == pytest.approx(0.1406, abs=5e-5)
    a, b = 1.0, 0.001
    assert rectangle_torsion_constant(a, b) == pytest.approx(
        a * b**3 / 3 * (1 - 0.630 * b / a), rel=1e-4
    )


def test_sections_override_and_fill():
    d = uniform_wing_dict()
    d["structure"]["sections"] = [{"start_m": 4.0, "end_m": 8.0, "ei_flap_nm2": 4.0e4}]
    wing = wing_from_dict(copy.deepcopy(d))
    secs = wing.structure.sections
    assert [(s.start_m, s.end_m) for s in secs] == [(0.0, 4.0), (4.0, 8.0), (8.0, 16.0)]
    assert [s.ei_flap_nm2 for s in secs] == [2e4, 4e4, 2e4]
    d["structure"]["sections"].append({"start_m": 6.0, "end_m": 10.0})
    with pytest.raises(ConfigError, match="overlap"):
        wing_from_dict(d)


def test_d31_out_of_range_blames_d31_not_the_angle(uav_path):
    """Issue 16 item 10: d31 = 1e300 made the moment per volt infinite, and the error blamed
    patches.angle_deg at build time; the file check now names d31 and its range."""
    with pytest.raises(ConfigError) as err:
        load_wing(uav_path, overrides={"patches": {"d31_m_v": 1e300}})
    assert err.value.field == "patches.d31_m_v"
    assert err.value.file == str(uav_path)


def test_aileron_effectiveness_error_names_the_wing_file(uav_path):
    """Issue 16 item 10: effectiveness 2 passed the reader and was refused by AileronParams
    under the placeholder file name '<aero>'; the reader now bounds it to [0, 1]."""
    aileron = {"start_m": 12.0, "end_m": 16.0, "effectiveness": 2.0}
    with pytest.raises(ConfigError) as err:
        load_wing(uav_path, overrides={"aero": {"aileron": aileron}})
    assert err.value.file == str(uav_path)
    assert err.value.field == "aero.aileron.effectiveness"


def test_patch_angle_of_90_degrees_is_refused(uav_path):
    """Issue 16 item 7: at 90° with spanwise_extent = "length" a patch spans an infinite
    width/cos β (a LinAlgError in `modes`); with "projected" 90° stays a valid wing."""
    with pytest.raises(ConfigError) as err:  # the shipped wing has spanwise_extent = "length"
        load_wing(uav_path, overrides={"patches": {"angle_deg": 90.0}})
    assert err.value.field == "patches.angle_deg"
    assert "< 90" in err.value.allowed
    projected = {"angle_deg": 90.0, "spanwise_extent": "projected"}
    assert load_wing(uav_path, overrides={"patches": projected}).patches is not None


def test_bad_kussner_choice_names_file_field_value_and_choices(uav_path):
    """``[aero] kussner`` is one of KUSSNER_CHOICES; a typo is a ConfigError naming the file,
    the field, the value and the choices (with a suggestion); the default is Sears &
    Sparks's two terms, so every existing wing file is unchanged."""
    from avc_mj.config.aero import KUSSNER_CHOICES, AeroParams

    assert load_wing(uav_path).aero.kussner == "sears_sparks"
    assert load_wing(uav_path, overrides={"aero": {"kussner": "minimax5"}}).aero.kussner == (
        "minimax5"
    )
    with pytest.raises(ConfigError) as err:
        load_wing(uav_path, overrides={"aero": {"kussner": "minimax"}})
    e = err.value
    assert (e.file, e.field, e.value) == (str(uav_path), "aero.kussner", "minimax")
    assert all(c in e.allowed for c in KUSSNER_CHOICES) and "did you mean 'minimax5'" in e.allowed
    with pytest.raises(ConfigError) as err:
        AeroParams(rho_kg_m3=1.2, speed_m_s=10.0, lift_slope_per_rad=6.0, kussner="jones")
    assert err.value.field == "kussner" and "minimax5" in err.value.allowed
