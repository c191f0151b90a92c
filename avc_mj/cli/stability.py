"""``avc-mj stability``: eigenvalues against flight speed; flutter and divergence."""

from __future__ import annotations

import argparse

from avc_mj.analysis import stability


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("stability", help="eigenvalues against flight speed; flutter, divergence")
    stability.add_arguments(p)
    p.set_defaults(func=stability.run_cli)
