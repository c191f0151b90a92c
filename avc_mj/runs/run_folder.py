"""A run folder written whole or not at all, and interrupts that cannot tear it.

A run writes its files into a staging folder beside the destination
(``.<name>.partial-<pid>-<token>``), created *before* the simulation (so an unwritable
destination is reported at once, not after minutes of simulation), and renames it into place
when every file is written. Two runs started into the same folder therefore never mix their
files: the second to finish finds the destination taken and keeps its own result under a
fresh sibling name, which it reports. An existing non-empty destination is refused unless
``overwrite`` is asked, and then replaced as a whole (nothing stale stays beside new files).

:func:`terminate_as_interrupt` makes SIGTERM and SIGHUP end a run like Ctrl-C (the record so
far is kept); :func:`deferred_interrupts` holds every such signal back while the files are
written and renamed, so a second Ctrl-C cannot tear the folder.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import os
import re
import secrets
import shutil
import signal
import threading
from collections.abc import Iterator
from pathlib import Path

from avc_mj.core.errors import ArgumentError

#: Signals that end a run like Ctrl-C does.
STOP_SIGNALS = tuple(
    s
    for s in (signal.SIGINT, getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None
)

_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,79}$")


def check_safe_name(name: str) -> bool:
    """True when ``name`` can be a folder name as it is (letters, digits, ``_ . -``)."""
    return bool(_SAFE_NAME.match(name)) and ".." not in name


def default_out_dir(name: str, root: Path | None = None) -> Path:
    """``<root>/<name>-<UTC timestamp>`` (``root`` defaults to ``runs``)."""
    if not check_safe_name(name):
        raise ArgumentError("name", name, "letters, digits, '_', '.', '-' (no path)")
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%SZ")
    return (root or Path("runs")) / f"{name}-{stamp}"


class RunFolder:
    """The staging folder of one run and its move into place.

    Parameters
    ----------
    destination : Path
        Where the run folder must end up.
    overwrite : bool
        Replace an existing non-empty destination (as a whole) instead of refusing it.
    """

    def __init__(self, destination: Path, overwrite: bool = False) -> None:
        self.destination = Path(destination)
        self.overwrite = overwrite
        d = self.destination
        if d.exists() and not d.is_dir():
            raise ArgumentError("out", str(d), "a folder path (a file is in the way)")
        if d.is_dir() and any(d.iterdir()) and not overwrite:
            raise ArgumentError(
                "out", str(d), "a new or empty folder (or pass --overwrite to replace it)"
            )
        token = f"{os.getpid()}-{secrets.token_hex(4)}"
        self.staging = d.parent / f".{d.name}.partial-{token}"
        try:
            self.staging.mkdir(parents=True)
            probe = self.staging / ".write-test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise ArgumentError(
                "out", str(d), f"a folder that can be written ({exc.strerror or exc})"
            ) from None
        self.final: Path | None = None

    def commit(self) -> Path:
        """Move the staging folder into place; returns where the run now is."""
        d = self.destination
        if d.is_dir() and self.overwrite:
            trash = d.parent / f".{d.name}.replaced-{secrets.token_hex(4)}"
            os.rename(d, trash)
            shutil.rmtree(trash, ignore_errors=True)
        elif d.is_dir() and not any(d.iterdir()):
            d.rmdir()
        try:
            os.rename(self.staging, d)
            self.final = d
        except OSError:  # another run took the destination meanwhile: keep ours beside it
            stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dT%H%M%S%fZ")
            alt = d.parent / f"{d.name}-{stamp}"
            os.rename(self.staging, alt)
            self.final = alt
        return self.final

    def discard(self) -> None:
        """Remove the staging folder (nothing was worth keeping)."""
        shutil.rmtree(self.staging, ignore_errors=True)


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP raise KeyboardInterrupt inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    previous = {}
    for s in STOP_SIGNALS:
        if s != signal.SIGINT:
            previous[s] = signal.signal(s, raise_interrupt)
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[list[int]]:
    """Hold SIGINT, SIGTERM and SIGHUP back inside the block.

    Yields the list of the signals received meanwhile (the caller decides what they mean
    once its work, e.g. writing and renaming files, is done).
    """
    if threading.current_thread() is not threading.main_thread():
        yield []
        return
    pending: list[int] = []

    def hold(signum: int, frame: object) -> None:
        pending.append(signum)

    previous = {s: signal.signal(s, hold) for s in STOP_SIGNALS}
    try:
        yield pending
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
