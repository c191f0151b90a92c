"""``avc-mj slew``: modes JSON of a slewing-beam file (hub clamped and free)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from avc_mj.cli.slewing import add_parser, modes_main
from avc_mj.config.slewing import load_slewing
from avc_mj.physics.slewing import analytic_omegas_rad_s
from tests.conftest import REPO

LAB = REPO / "scenarios" / "slewing" / "lab_beam.toml"


@pytest.mark.parametrize("hub", ["clamped", "free"])
def test_modes_json_matches_analytic(capsys, hub):
    assert modes_main(LAB, hub, True) == 0
    out = json.loads(capsys.readouterr().out)
    omega = np.array([m["omega_rad_s"] for m in out["modes"]])
    exact = analytic_omegas_rad_s(load_slewing(LAB), hub, len(omega))
    assert out["hub"] == hub and set(out["modes"][0]) >= {"index", "kind", "freq_hz"}
    assert np.allclose(omega, exact, rtol=1e-6)


def test_parser_routes_slew_actions(capsys):
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["slew", "modes", str(LAB), "--hub", "free"])
    assert args.func(args) == 0 and "hub free" in capsys.readouterr().out
    args = parser.parse_args(["slew", "modes", str(REPO / "missing.toml")])
    assert args.func(args) == 2 and "does not exist" in capsys.readouterr().err
