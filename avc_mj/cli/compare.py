"""``avc-mj compare``: the modal and MuJoCo models of a wing side by side."""

from __future__ import annotations

import argparse

from avc_mj.analysis import compare


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="compare the modal and MuJoCo models of a wing")
    compare.add_arguments(p)
    p.set_defaults(func=compare.run_cli)
