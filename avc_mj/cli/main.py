"""The ``avc-mj`` command line. One subcommand per job; ``avc-mj SUBCOMMAND --help``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from avc_mj.core.errors import AvcMjError
from avc_mj.data import scenarios_dir

REPO_ROOT = Path(__file__).resolve().parent.parent.parent


def _modal_for(path: str, bending: int | None, torsion: int | None):
    from avc_mj.config.wing import load_wing
    from avc_mj.modal.model import ModalModel

    wing = load_wing(path)
    return ModalModel(wing, bending, torsion)


# -- modes / piezo ------------------------------------------------------------------------
def cmd_modes(args: argparse.Namespace) -> int:
    model = _modal_for(args.wing, args.bending_modes, args.torsion_modes)
    modes = model.modes
    if args.json:
        out = {
            "wing": model.wing.name,
            "modes": [
                {
                    "index": m.index,
                    "kind": m.kind,
                    "omega_rad_s": m.omega_rad_s,
                    "freq_hz": m.freq_hz,
                    "damping_ratio": m.damping_ratio,
                }
                for m in modes
            ],
        }
        print(json.dumps(out, indent=2))
        return 0
    print(f"wing: {model.wing.name}  ({model.nb} bending + {model.nt} torsion assumed modes)")
    print(f"{'index':>5}  {'kind':<8}  {'omega rad/s':>12}  {'f Hz':>10}  {'damping':>8}")
    for m in modes:
        print(
            f"{m.index:>5}  {m.kind:<8}  {m.omega_rad_s:>12.5g}  {m.freq_hz:>10.5g}  "
            f"{m.damping_ratio:>8.4f}"
        )
    return 0


def cmd_piezo(args: argparse.Namespace) -> int:
    model = _modal_for(args.wing, args.bending_modes, args.torsion_modes)
    if args.json:
        out = {
            "modes": model.coordinate_labels,
            "patches": model.patch_labels,
            "force_per_volt": model.Eu.tolist(),
        }
        print(json.dumps(out, indent=2))
        return 0
    print(f"wing: {model.wing.name}: generalized force per volt (rows: modes, N·m/V or N/V)")
    header = " ".join(f"{p:>11}" for p in model.patch_labels)
    print(f"{'':<10} {header}")
    for label, row in zip(model.coordinate_labels, model.Eu, strict=True):
        print(f"{label:<10} " + " ".join(f"{v:>11.4e}" for v in row))
    if model.n_patches:
        print(f"voltage limit: {model.v_max_v[0]:.6g} V per patch")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job: the demo scenario (scenarios/demo.toml)."""
    ns = argparse.Namespace(
        scenario=str(scenarios_dir() / "demo.toml"),
        out=args.out,
        seed=None,
        no_rerun=False,
        quiet=False,
        picture=True,
    )
    return cmd_run(ns)


# -- scenarios -----------------------------------------------------------------------------
def cmd_run(args: argparse.Namespace) -> int:
    from avc_mj.runs.scenario import load_scenario
    from avc_mj.runs.scenario_run import default_out_dir, format_table, run_scenario

    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else default_out_dir(scenario)
    print(f"scenario {scenario.name}: {len(scenario.variants)} variant(s) -> {out}")
    result = run_scenario(
        scenario,
        out,
        seed=args.seed,
        rerun=False if args.no_rerun else None,
        progress=not args.quiet,
    )
    print(format_table(result.summary))
    for f in result.files:
        print(f"  wrote {f}")
    if getattr(args, "picture", False):
        _copy_demo_picture(result)
    bad = [n for n, v in result.summary["variants"].items() if v.get("status") != "completed"]
    for n in bad:
        v = result.summary["variants"][n]
        print(
            f"avc-mj: variant '{n}' {v.get('status')}: {v.get('status_detail', '')}",
            file=sys.stderr,
        )
    return 1 if bad else 0


def _copy_demo_picture(result) -> None:
    """Refresh docs/demo.png (the README picture) from the demo's tip-twist plot."""
    src = result.out_dir / "tip_twist.png"
    if src.is_file():
        from avc_mj.core.files import atomic_write_bytes

        atomic_write_bytes(REPO_ROOT / "docs" / "demo.png", src.read_bytes())
        print(f"  README picture: {REPO_ROOT / 'docs' / 'demo.png'}")


def cmd_list(args: argparse.Namespace) -> int:
    from avc_mj.runs.scenario import load_scenario

    for path in sorted(scenarios_dir().glob("*.toml")):
        try:
            sc = load_scenario(path)
            print(f"{path.name:<28} {len(sc.variants)} variant(s)  {sc.description}")
        except AvcMjError as exc:
            print(f"{path.name:<28} INVALID: {exc}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from avc_mj.results.rerun_log import view

    path = Path(args.dir)
    rrd = path / "recording.rrd" if path.is_dir() else path
    if not rrd.is_file():
        print(f"avc-mj: no recording at {rrd}", file=sys.stderr)
        return 2
    view(rrd)
    return 0


# -- models ----------------------------------------------------------------------------
def cmd_mjcf(args: argparse.Namespace) -> int:
    from avc_mj.config.wing import load_wing
    from avc_mj.mj.build import regenerate_shipped, write_mjcf

    if args.all:
        for p in regenerate_shipped():
            print(f"wrote {p}")
        return 0
    if not args.wing or not args.output:
        print("avc-mj mjcf: give WING.toml and -o FILE.xml, or --all", file=sys.stderr)
        return 2
    path = write_mjcf(load_wing(args.wing), args.output, segments=args.segments)
    print(f"wrote {path}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from avc_mj.analysis import compare

    return compare.run_cli(args)


def cmd_stability(args: argparse.Namespace) -> int:
    from avc_mj.analysis import stability

    return stability.run_cli(args)


# -- parser --------------------------------------------------------------------------------
def _add_mode_counts(p: argparse.ArgumentParser) -> None:
    p.add_argument("--bending-modes", type=int, default=None, help="override the file's count")
    p.add_argument("--torsion-modes", type=int, default=None, help="override the file's count")


def _add_optional(p: argparse.ArgumentParser, module: str) -> None:
    """Arguments defined by the module that implements the subcommand."""
    import importlib

    importlib.import_module(module).add_arguments(p)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="avc-mj",
        description="Flexible wings with tilted piezo patches: modal and MuJoCo models, "
        "aerodynamics, gusts and active vibration control.",
    )
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND", required=True)

    p = sub.add_parser("modes", help="natural modes of the modal model of a wing file")
    p.add_argument("wing", help="wing TOML file")
    p.add_argument("--json", action="store_true", help="print JSON")
    _add_mode_counts(p)
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("piezo", help="per-volt generalized forces of the patches")
    p.add_argument("wing", help="wing TOML file")
    p.add_argument("--json", action="store_true", help="print JSON")
    _add_mode_counts(p)
    p.set_defaults(func=cmd_piezo)

    p = sub.add_parser("demo", help="the main job (what `make demo` runs): scenarios/demo.toml")
    p.add_argument("--out", default=None, help="output directory (default runs/demo-<time>)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("run", help="run every variant of a scenario file")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", default=None, help="output directory (default runs/<name>-<time>)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--no-rerun", action="store_true", help="do not write recording.rrd")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("list", help="list the shipped scenarios")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("view", help="open a run's recording in the Rerun viewer (local only)")
    p.add_argument("dir", help="a run directory or a .rrd file")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF) of a wing file")
    p.add_argument("wing", nargs="?", help="wing TOML file")
    p.add_argument("-o", "--output", help="output .xml file")
    p.add_argument("--segments", type=int, default=None, help="override the segment count")
    p.add_argument("--all", action="store_true", help="regenerate the shipped mjcf/*.xml")
    p.set_defaults(func=cmd_mjcf)

    p = sub.add_parser("compare", help="compare the modal and MuJoCo models of a wing")
    _add_optional(p, "avc_mj.analysis.compare")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("stability", help="eigenvalues against flight speed; flutter, divergence")
    _add_optional(p, "avc_mj.analysis.stability")
    p.set_defaults(func=cmd_stability)

    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except AvcMjError as exc:
        print(f"avc-mj: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
