"""The SQLite results of a campaign: one row per case, written as each case finishes.

Table ``cases``: ``idx`` (the point's position in the campaign), ``hash`` (of its inputs,
:meth:`avc_mj.runs.campaign.Campaign.case_hash`; the key), ``inputs`` (JSON), ``status``
(``pending`` until run; then ``completed``, ``diverged``, ``interrupted`` or ``error``),
``detail``, ``metrics`` (JSON: the MuJoCo envelope of the case), ``linear`` (JSON: the
linear screen's envelope), ``run_time_s``, ``finished_utc``. Table ``meta``: the campaign
file's text and name. Every result is committed on its own (SQLite's journal makes each
commit atomic), so a killed campaign loses only the cases that were running.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import sqlite3
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: Statuses of a finished case (a diverged case is a result; errors are retried on resume).
DONE = ("completed", "diverged")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS cases (
    idx INTEGER NOT NULL,
    hash TEXT PRIMARY KEY,
    inputs TEXT NOT NULL,
    status TEXT NOT NULL DEFAULT 'pending',
    detail TEXT NOT NULL DEFAULT '',
    metrics TEXT NOT NULL DEFAULT '{}',
    linear TEXT NOT NULL DEFAULT '{}',
    run_time_s REAL,
    finished_utc TEXT
);
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
"""


class CampaignDB:
    """A campaign's database file (created when missing)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.con = sqlite3.connect(self.path, timeout=30.0)
        self.con.executescript(_SCHEMA)
        self.con.commit()

    def close(self) -> None:
        self.con.close()

    def __enter__(self) -> CampaignDB:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_meta(self, **items: str) -> None:
        self.con.executemany(
            "INSERT OR REPLACE INTO meta(key, value) VALUES (?, ?)", list(items.items())
        )
        self.con.commit()

    def meta(self, key: str) -> str | None:
        row = self.con.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def add_cases(self, rows: Iterable[tuple[int, str, dict[str, Any]]]) -> None:
        """Register (idx, hash, inputs) rows; cases already present are left as they are."""
        self.con.executemany(
            "INSERT OR IGNORE INTO cases(idx, hash, inputs) VALUES (?, ?, ?)",
            [(i, h, json.dumps(p, sort_keys=True)) for i, h, p in rows],
        )
        self.con.commit()

    def pending(self, hashes: Iterable[str] | None = None) -> list[str]:
        """Hashes of the cases not done (pending, error, interrupted), in index order."""
        rows = self.con.execute(
            f"SELECT hash FROM cases WHERE status NOT IN {DONE!r} ORDER BY idx"
        ).fetchall()
        keep = None if hashes is None else set(hashes)
        return [r[0] for r in rows if keep is None or r[0] in keep]

    def record(self, row: dict[str, Any]) -> None:
        """Store one case's result and commit."""
        self.con.execute(
            "UPDATE cases SET status = ?, detail = ?, metrics = ?, run_time_s = ?, "
            "finished_utc = ? WHERE hash = ?",
            (
                row["status"],
                row.get("detail", ""),
                json.dumps(row.get("metrics", {}), sort_keys=True),
                row.get("run_time_s"),
                _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                row["hash"],
            ),
        )
        self.con.commit()

    def record_linear(self, items: Iterable[tuple[str, dict[str, Any]]]) -> None:
        """Store the linear screen's envelope of many cases in one transaction."""
        self.con.executemany(
            "UPDATE cases SET linear = ? WHERE hash = ?",
            [(json.dumps(m, sort_keys=True), h) for h, m in items],
        )
        self.con.commit()

    def rows(self, hashes: Iterable[str] | None = None) -> list[dict[str, Any]]:
        """Every case (or those given) as a dict with decoded JSON columns, by index."""
        cur = self.con.execute(
            "SELECT idx, hash, inputs, status, detail, metrics, linear, run_time_s, "
            "finished_utc FROM cases ORDER BY idx"
        )
        keep = None if hashes is None else set(hashes)
        out = []
        for idx, h, inp, st, det, met, lin, rt, fin in cur.fetchall():
            if keep is not None and h not in keep:
                continue
            out.append(
                {
                    "idx": idx,
                    "hash": h,
                    "inputs": json.loads(inp),
                    "status": st,
                    "detail": det,
                    "metrics": json.loads(met),
                    "linear": json.loads(lin),
                    "run_time_s": rt,
                    "finished_utc": fin,
                }
            )
        return out

    def counts(self) -> dict[str, int]:
        """Number of cases per status."""
        return dict(self.con.execute("SELECT status, COUNT(*) FROM cases GROUP BY status"))

    def export_csv(self, path: str | Path) -> Path:
        """One line per case: index, hash, status, inputs, MuJoCo metrics and linear metrics
        (``lin_`` prefix), run time; columns are the union over the cases."""
        rows = self.rows()
        inputs = sorted({k for r in rows for k in r["inputs"]})
        mets = sorted({k for r in rows for k in r["metrics"]})
        lins = sorted({k for r in rows for k in r["linear"]})
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(
                ["idx", "hash", "status", *inputs, *mets, *(f"lin_{k}" for k in lins),
                 "run_time_s", "detail"]
            )  # fmt: skip
            for r in rows:
                w.writerow(
                    [r["idx"], r["hash"], r["status"]]
                    + [r["inputs"].get(k, "") for k in inputs]
                    + [_cell(r["metrics"].get(k)) for k in mets]
                    + [_cell(r["linear"].get(k)) for k in lins]
                    + [r["run_time_s"], r["detail"]]
                )
        tmp.replace(path)
        return path


def _cell(v: Any) -> Any:
    return "" if v is None else repr(v) if isinstance(v, float) else v
