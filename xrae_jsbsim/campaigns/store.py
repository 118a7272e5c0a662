"""The results table of a campaign: one CSV row per variant, durable as it is written.

Each row is written whole, flushed and fsynced before the next result is
taken, so a campaign killed at any moment keeps every row it had finished;
at most the row being written is torn, and opening the table again cuts a
torn last line off. Rows are keyed by the variant id: re-opening the table
tells which variants are done. A variant run again (``--retry-failed``)
gets a new row; the last row of an id wins.

Columns: ``variant_id, status, recovered, reason``, the parameters, the
recorded metrics, then ``elapsed_s, worker, error, overrides`` (JSON).
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from xrae_jsbsim.campaigns.campaign import CampaignError

__all__ = ["HEAD_COLUMNS", "TAIL_COLUMNS", "ResultStore", "StoreError", "parse_cell"]

HEAD_COLUMNS: tuple[str, ...] = ("variant_id", "status", "recovered", "reason")
TAIL_COLUMNS: tuple[str, ...] = ("elapsed_s", "worker", "error", "overrides")


class StoreError(CampaignError):
    """The results table cannot be used (other columns, unreadable)."""


def parse_cell(text: str) -> Any:
    """A CSV cell back to a value: '' -> None, numbers, true/false, else the text.

    >>> [parse_cell(s) for s in ("", "3", "0.25", "inf", "True", "native")]
    [None, 3, 0.25, inf, True, 'native']
    """
    if text == "":
        return None
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return str(value)


class ResultStore:
    """Append-only results table at ``path`` with the given columns.

    Parameters
    ----------
    path
        The CSV file; created with its header when missing.
    columns
        Full column list (see module docstring).

    Raises
    ------
    StoreError
        The existing file has other columns: it belongs to another campaign.
    """

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        self.rows: dict[str, dict[str, Any]] = {}
        self._appended = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            self._load()
        else:
            self._write(",".join(self.columns) + "\n")

    def _load(self) -> None:
        raw = self.path.read_bytes()
        if not raw.endswith(b"\n"):
            # A torn last row (killed while writing): keep the complete ones.
            raw = raw[: raw.rfind(b"\n") + 1]
            with self.path.open("r+b") as f:
                f.truncate(len(raw))
                f.flush()
                os.fsync(f.fileno())
        reader = csv.reader(io.StringIO(raw.decode("utf-8"), newline=""))
        header = next(reader, None)
        if header is None:
            self._write(",".join(self.columns) + "\n")
            return
        if tuple(header) != self.columns:
            missing = sorted(set(self.columns) - set(header))
            extra = sorted(set(header) - set(self.columns))
            raise StoreError(
                f"{self.path}: written by a different campaign (columns missing: "
                f"{', '.join(missing) or 'none'}; unexpected: {', '.join(extra) or 'none'}); "
                "choose another --out or remove the file"
            )
        for cells in reader:
            if len(cells) != len(self.columns):
                continue  # not a row this code wrote whole; the variant runs again
            row = {c: parse_cell(v) for c, v in zip(self.columns, cells, strict=True)}
            row["variant_id"] = cells[0]  # ids stay text even when all digits
            self.rows[cells[0]] = row

    def _write(self, text: str) -> None:
        with self.path.open("a", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())

    def append(self, row: Mapping[str, Any]) -> None:
        """Write ``row`` (column -> value; missing columns empty) durably."""
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(
            [_cell(row.get(c)) for c in self.columns])
        self._write(buf.getvalue())
        self.rows[str(row["variant_id"])] = {c: row.get(c) for c in self.columns}
        self._appended += 1

    @property
    def appended(self) -> int:
        """Rows written by this object (not counting those read at opening)."""
        return self._appended

    def done(self, variant_id: str, retry_failed: bool = False) -> bool:
        """Whether ``variant_id`` has a row (a failed row counts unless ``retry_failed``)."""
        row = self.rows.get(variant_id)
        if row is None:
            return False
        return not (retry_failed and row.get("status") != "ok")
