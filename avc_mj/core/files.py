"""Result files written whole or not at all.

Every writer goes through :func:`atomic_path`: the content is written to a temporary file
in the destination's directory, flushed and ``fsync``-ed, then moved over the destination
with :func:`os.replace` (atomic on POSIX and Windows within one file system). If the writer
raises, the temporary file is removed and an existing destination is left untouched, so a
reader never sees a half-written file.

Record files (:func:`save_records_npz`) use the keys ``"<variant>/t_s"`` and
``"<variant>/<signal>"``; recorded 3D frames, when present, go under
``"<variant>/frames/<field>"``. Status and metadata belong in the JSON summary.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from avc_mj.core.errors import ArgumentError, ConfigError
from avc_mj.core.record import Record

# Process umask, read once at import (os.umask can only be read by setting it), so that
# atomically written files get the same permissions as files made by open().
_UMASK = os.umask(0)
os.umask(_UMASK)


def _fsync_dir(directory: Path) -> None:
    """Persist a rename in ``directory`` (no-op where directories cannot be opened)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it over ``path``.

    For writers that want a file name rather than a file object (e.g. Rerun's
    ``RecordingStream.save``). The temporary file exists (empty) when the block starts.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination; its directory must exist.

    Yields
    ------
    pathlib.Path
        The temporary file to write.
    """
    dest = Path(path)
    if not dest.parent.is_dir():
        raise ArgumentError("path", str(dest), "a path in an existing directory")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=dest.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        mode = dest.stat().st_mode & 0o777 if dest.exists() else 0o666 & ~_UMASK
        os.chmod(tmp, mode)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_dir(dest.parent)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "wb", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file for writing; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Final destination.
    mode : {"wb", "w"}
        Binary or text mode.
    **kwargs
        Passed to :func:`open` (e.g. ``encoding``, ``newline``).
    """
    if mode not in ("wb", "w"):
        raise ArgumentError("mode", mode, "'wb' or 'w'")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh
        fh.flush()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (no newline translation); returns the path."""
    with atomic_open(path, "w", encoding=encoding, newline="") as fh:
        fh.write(text)
    return Path(path)


def atomic_save_npz(path: str | os.PathLike, **arrays: np.ndarray) -> Path:
    """Save arrays to a compressed ``.npz`` at exactly ``path`` (no suffix added).

    Keys may contain ``/`` (pass them as ``**{"a/b": x}``). Object arrays are refused so
    the file loads with ``allow_pickle=False``.
    """
    clean = {}
    for key, val in arrays.items():
        a = np.asarray(val)
        if a.dtype.hasobject:
            raise ArgumentError(key, a.dtype, "a numeric, bool or string array")
        clean[key] = a
    with atomic_open(path, "wb") as fh:
        np.savez_compressed(fh, **clean)
    return Path(path)


def to_jsonable(obj: Any, where: str = "obj") -> Any:
    """Convert ``obj`` to plain JSON types.

    numpy scalars and arrays become Python numbers and (nested) lists, tuples become
    lists, paths become strings, dataclass instances become dicts, and non-finite floats
    (NaN, +-inf) become ``None`` (JSON ``null``: strict JSON has no NaN).

    Raises
    ------
    ConfigError
        For a type with no JSON form, naming where it was found.
    """
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), where)
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item(), where)
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v, f"{where}[{k!r}]") for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v, f"{where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj), where)
    raise ArgumentError(where, type(obj).__name__, "a JSON-convertible value")


def atomic_write_json(path: str | os.PathLike, obj: Any, indent: int | None = 2) -> Path:
    """Write ``obj`` as strict JSON (see :func:`to_jsonable`), atomically."""
    text = json.dumps(to_jsonable(obj), indent=indent, allow_nan=False, ensure_ascii=False)
    return atomic_write_text(path, text + "\n")


def records_to_arrays(records: Iterable[Record]) -> dict[str, np.ndarray]:
    """Flatten records to the ``"<variant>/<signal>"`` key layout of the NPZ file."""
    out: dict[str, np.ndarray] = {}
    for rec in records:
        if f"{rec.name}/t_s" in out:
            raise ArgumentError("records", rec.name, "unique variant names")
        out[f"{rec.name}/t_s"] = np.array(rec.t_s)
        for sig in rec.signal_widths:
            out[f"{rec.name}/{sig}"] = np.array(rec.signal(sig))
        if rec.n_frames:
            for fld, arr in rec.frames._asdict().items():
                out[f"{rec.name}/frames/{fld}"] = np.array(arr)
    return out


def save_records_npz(path: str | os.PathLike, records: Iterable[Record]) -> Path:
    """Save the trimmed time histories of ``records`` to one compressed NPZ file."""
    return atomic_save_npz(path, **records_to_arrays(records))


def load_records_npz(path: str | os.PathLike) -> dict[str, dict[str, np.ndarray]]:
    """Load a file written by :func:`save_records_npz`.

    Returns
    -------
    dict
        ``{variant: {"t_s": ..., "<signal>": ..., "frames/<field>": ...}}``.
    """
    out: dict[str, dict[str, np.ndarray]] = {}
    with np.load(Path(path), allow_pickle=False) as data:
        for key in data.files:
            variant, sep, name = key.partition("/")
            if not sep or not name:
                raise ConfigError(str(path), key, None, "keys of the form '<variant>/<signal>'")
            out.setdefault(variant, {})[name] = data[key]
    return out
