"""The import contracts of tests/layers.py hold, and a forbidden import breaks them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from layers import check, module_files

REPO = Path(__file__).resolve().parent.parent


def test_the_tree_keeps_its_import_contracts() -> None:
    assert check(REPO) == []
    assert len(module_files(REPO)) > 40  # the checker sees the whole package


@pytest.mark.parametrize(
    ("victim", "line", "expected"),
    [
        ("avc_mj/mj/build.py", "from avc_mj.modal.model import ModalModel", "its own layer"),
        ("avc_mj/physics/aero.py", "from avc_mj.mj.build import WingModel", "a higher layer"),
        ("controllers/lqr.py", "from avc_mj.core.errors import ConfigError", "a higher layer"),
        ("controllers/ppf.py", "import mujoco", "imports mujoco"),
        # files.py imports record.py: record importing files closes a cycle
        ("avc_mj/core/record.py", "import avc_mj.core.files", "import cycle"),
    ],
)
def test_a_forbidden_import_is_reported(tmp_path, victim, line, expected) -> None:
    for folder in ("avc_mj", "controllers"):
        shutil.copytree(REPO / folder, tmp_path / folder, ignore=shutil.ignore_patterns("*.pyc"))
    target = tmp_path / victim
    text = target.read_text(encoding="utf-8")
    target.write_text(f"{line}\n{text}", encoding="utf-8")
    problems = check(tmp_path)
    assert any(expected in p for p in problems), problems
