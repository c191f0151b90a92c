"""Reading TOML tables with checked fields.

Every wing and scenario file is read through :class:`Table`: each ``get_*`` names the field,
checks type, finiteness and range, and raises :class:`avc_mj.core.errors.ConfigError` with the file,
the dotted field path, the value and what is allowed. :meth:`Table.finish` rejects the keys no
one asked for, suggesting the nearest known key.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from avc_mj.core.errors import ConfigError

#: Sentinel: the field is required.
MISSING: Any = object()


#: Largest config file read, bytes: a wing or scenario file is a few kB; this refuses a
#: device such as /dev/zero or a mistaken data file before it fills the memory.
MAX_FILE_BYTES = 4 * 1024 * 1024


def read_text(path: str | Path) -> str:
    """The text of a config file: a regular UTF-8 file of at most :data:`MAX_FILE_BYTES`."""
    path = Path(path)
    try:
        if not path.exists():
            raise ConfigError(str(path), "<file>", None, "the file does not exist")
        if not path.is_file():
            raise ConfigError(str(path), "<file>", None, "a regular file (not a folder or device)")
        with path.open("rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(str(path), "<file>", None, f"a readable file ({exc})") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ConfigError(str(path), "<file>", None, f"a file of at most {MAX_FILE_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "<file>", None, f"a UTF-8 text file ({exc})") from None


def parse_toml(text: str, path: str | Path) -> dict[str, Any]:
    """Parse TOML text read from ``path``, turning syntax errors into :class:`ConfigError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "<file>", None, f"valid TOML ({exc})") from None
    except RecursionError:
        raise ConfigError(str(path), "<file>", None, "TOML without absurdly deep nesting") from None


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read and parse a TOML config file (see :func:`read_text`, :func:`parse_toml`)."""
    return parse_toml(read_text(path), path)


class Table:
    """A TOML table being read field by field.

    Parameters
    ----------
    data : dict
        The parsed table.
    file : str
        File name for error messages.
    path : str
        Dotted path of this table inside the file ("" for the top level).
    """

    def __init__(self, data: Any, file: str, path: str = "") -> None:
        if not isinstance(data, dict):
            raise ConfigError(file, path or "<top>", data, "a table")
        self.data = data
        self.file = file
        self.path = path
        self._known: set[str] = set()

    # -- helpers -------------------------------------------------------------------------
    def field(self, key: str) -> str:
        """Dotted path of ``key`` in this table."""
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, value: object, allowed: str) -> ConfigError:
        """A :class:`ConfigError` for ``key`` of this table."""
        return ConfigError(self.file, self.field(key), value, allowed)

    def has(self, key: str) -> bool:
        """True when ``key`` is present (and marks it as known)."""
        self._known.add(key)
        return key in self.data

    def _raw(self, key: str, default: Any) -> Any:
        self._known.add(key)
        if key in self.data:
            return self.data[key]
        if default is MISSING:
            raise self.error(key, None, "this field is required")
        return default

    # -- typed getters -------------------------------------------------------------------
    def get_float(
        self,
        key: str,
        default: Any = MISSING,
        *,
        min: float | None = None,
        max: float | None = None,
        min_exclusive: bool = False,
        max_exclusive: bool = False,
        allow_none: bool = False,
    ) -> float:
        """A finite real number within [min, max] (bounds optional, exclusive on request)."""
        value = self._raw(key, default)
        if value is None and allow_none:
            return None  # type: ignore[return-value]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(
                key, value, f"a number{_range_text(min, max, min_exclusive, max_exclusive)}"
            )
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, value, "a finite number")
        too_low = min is not None and (value <= min if min_exclusive else value < min)
        too_high = max is not None and (value >= max if max_exclusive else value > max)
        if too_low or too_high:
            raise self.error(
                key, value, f"a number{_range_text(min, max, min_exclusive, max_exclusive)}"
            )
        return value

    def get_positive(self, key: str, default: Any = MISSING) -> float:
        """A finite number > 0."""
        return self.get_float(key, default, min=0.0, min_exclusive=True)

    def get_int(
        self, key: str, default: Any = MISSING, *, min: int | None = None, max: int | None = None
    ) -> int:
        """An integer within [min, max]."""
        value = self._raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, value, f"an integer{_range_text(min, max, False, False)}")
        if (min is not None and value < min) or (max is not None and value > max):
            raise self.error(key, value, f"an integer{_range_text(min, max, False, False)}")
        return value

    def get_bool(self, key: str, default: Any = MISSING) -> bool:
        """true or false."""
        value = self._raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, value, "true or false")
        return value

    def get_str(
        self, key: str, default: Any = MISSING, *, choices: Iterable[str] | None = None
    ) -> str:
        """A string, optionally one of ``choices``."""
        value = self._raw(key, default)
        if not isinstance(value, str):
            raise self.error(
                key, value, "a string" + (f", one of {sorted(choices)}" if choices else "")
            )
        if choices is not None and value not in choices:
            choices = sorted(choices)
            near = difflib.get_close_matches(value, choices, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise self.error(key, value, f"one of {choices}{hint}")
        return value

    def get_table(self, key: str, required: bool = False) -> Table | None:
        """A sub-table, or None when absent and not required."""
        value = self._raw(key, MISSING if required else None)
        if value is None:
            return None
        if not isinstance(value, dict):
            raise self.error(key, value, "a table")
        return Table(value, self.file, self.field(key))

    def get_table_list(self, key: str) -> list[Table]:
        """An array of tables (``[[key]]``); empty when absent."""
        value = self._raw(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(key, value, "an array of tables ([[...]])")
        return [Table(v, self.file, f"{self.field(key)}[{i}]") for i, v in enumerate(value)]

    def get_float_list(
        self, key: str, default: Any = MISSING, *, min: float | None = None
    ) -> list[float]:
        """An array of finite numbers."""
        value = self._raw(key, default)
        ok = isinstance(value, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value
        )
        if not ok or (min is not None and any(v < min for v in value)):
            raise self.error(
                key, value, "an array of finite numbers" + (f" >= {min}" if min is not None else "")
            )
        return [float(v) for v in value]

    def finish(self) -> None:
        """Reject keys nobody read, suggesting the nearest known key."""
        for key in self.data:
            if key not in self._known:
                near = difflib.get_close_matches(key, sorted(self._known), n=1, cutoff=0.5)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                known = ", ".join(sorted(self._known)) or "none"
                raise self.error(key, self.data[key], f"an unknown key{hint} (known keys: {known})")


def _range_text(lo: float | None, hi: float | None, lo_ex: bool, hi_ex: bool) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_ex else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_ex else '<='} {hi:g}")
    return (" " + " and ".join(parts)) if parts else ""
