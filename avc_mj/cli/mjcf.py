"""``avc-mj mjcf``: write the MuJoCo model (MJCF) of a wing file."""

from __future__ import annotations

import argparse
import sys

from avc_mj.config.wing import load_wing
from avc_mj.core.errors import ArgumentError
from avc_mj.mj.build import regenerate_shipped, write_mjcf


def cmd_mjcf(args: argparse.Namespace) -> int:
    if args.all:
        for p in regenerate_shipped():
            print(f"wrote {p}")
        return 0
    if not args.wing or not args.output:
        print("avc-mj mjcf: give WING.toml and -o FILE.xml, or --all", file=sys.stderr)
        return 2
    wing = load_wing(args.wing)
    try:
        path = write_mjcf(wing, args.output, segments=args.segments)
    except OSError as exc:
        raise ArgumentError(
            "--output", args.output, f"a file that can be written ({exc.strerror or exc})"
        ) from None
    print(f"wrote {path}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF) of a wing file")
    p.add_argument("wing", nargs="?", help="wing TOML file")
    p.add_argument("-o", "--output", help="output .xml file")
    p.add_argument("--segments", type=int, default=None, help="override the segment count")
    p.add_argument("--all", action="store_true", help="regenerate the shipped mjcf/*.xml")
    p.set_defaults(func=cmd_mjcf)
