"""Where the shipped scenarios, wing files and MJCF models are.

In a source checkout they are the repository's ``scenarios/`` and ``mjcf/`` folders; in an
installed wheel they travel inside the package as ``avc_mj/data/scenarios`` and
``avc_mj/data/mjcf`` (``pyproject.toml`` maps the folders there). Either way these functions
return the folder, so ``avc-mj list`` and ``avc-mj demo`` work from any directory.
"""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent
_REPO = _HERE.parent.parent


def _shipped(name: str) -> Path:
    for candidate in (_HERE / name, _REPO / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"avc-mj: the shipped '{name}' folder is missing (looked in {_HERE})")


def scenarios_dir() -> Path:
    """The shipped scenario files (``wings/`` holds the wing files)."""
    return _shipped("scenarios")


def wings_dir() -> Path:
    """The shipped wing files."""
    return scenarios_dir() / "wings"


def mjcf_dir() -> Path:
    """The checked-in MJCF models."""
    return _shipped("mjcf")
