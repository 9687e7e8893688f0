"""The results table of a sweep: one row per case, stored as Parquet (pyarrow).

A row holds the case's ``kind`` and ``case_key`` (the canonical text of its kind and parameters: two cases
with the same key are the same run), its parameters, its ``status`` and outcome, ``fault`` (the error of a
case that raised, ran past its time limit or lost its worker; None otherwise), the ``revision`` of lcw
that ran it (:func:`revision`) and ``wall_time_s``. Cases of several kinds share one table; a column
another kind does not have is null in its rows.

Columns are numbers, booleans, text or lists of them; NaN stays NaN (Parquet keeps it apart from null).
Read a table with ``pyarrow.parquet.read_table(path)`` (``.to_pandas()`` for a DataFrame) or
:func:`read_rows`.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from lcw import version
from lcw.errors import SweepError

if TYPE_CHECKING:
    import pyarrow as pa

FIRST = ("kind", "case_key")
LAST = ("status", "fault", "revision", "wall_time_s")
"""Columns placed first and last; the parameters and the outcome between them."""


def case_key(kind: str, parameters: dict) -> str:
    """The canonical text of a case: its kind and parameters as JSON with sorted keys (floats exactly)."""
    return json.dumps({"kind": kind, **parameters}, sort_keys=True, separators=(",", ":"), allow_nan=True)


@functools.cache
def revision() -> str:
    """lcw's version, with ``+git.<revision>`` (and ``.dirty`` for uncommitted changes to tracked files)
    when lcw runs from a git checkout."""
    text = version.__version__
    where = Path(version.__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=where,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."],
            cwd=where,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return text
    return f"{text}+git.{head}" + (".dirty" if dirty else "") if head else text


def columns(rows: Sequence[dict]) -> list[str]:
    """The union of the rows' columns: :data:`FIRST`, then the others in order of appearance, then
    :data:`LAST`."""
    seen = dict.fromkeys(FIRST)
    for row in rows:
        seen.update(dict.fromkeys(row))
    middle = [c for c in seen if c not in FIRST and c not in LAST]
    return [*FIRST, *middle, *(c for c in LAST if c in seen)]


def to_arrow(rows: Sequence[dict]) -> pa.Table:
    """The rows as a ``pyarrow.Table`` (a column missing from a row is null there)."""
    import pyarrow as pa

    data = {}
    for name in columns(rows):
        values = [row.get(name) for row in rows]
        try:
            data[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError) as exc:
            kinds = sorted({type(v).__name__ for v in values if v is not None})
            raise SweepError(
                f"table column {name!r} mixes values of types {', '.join(kinds)}: {exc}"
            ) from None
    return pa.table(data)


def normalize(rows: Sequence[dict]) -> list[dict]:
    """The rows as a table gives them back: every column in every row, lists for tuples, ints as the
    column's type. Rows of a sweep are returned in this form, so that they compare equal to the table's."""
    return to_arrow(rows).to_pylist() if rows else []


def write_rows(path: Path, rows: Sequence[dict]) -> None:
    """Write the table at ``path`` (Parquet), replacing it in one step (a file at ``path`` is always
    whole)."""
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    pq.write_table(to_arrow(rows), tmp)
    os.replace(tmp, path)


def read_rows(path: Path) -> list[dict]:
    """The rows of the table at ``path``. Raises :class:`lcw.errors.SweepError` if it is not a sweep table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(Path(path))
    except (OSError, pa.ArrowInvalid) as exc:
        raise SweepError(f"cannot read the sweep table {path}: {exc}") from None
    if "case_key" not in table.column_names:
        raise SweepError(f"{path} is not a sweep table (no column 'case_key')")
    return table.to_pylist()


def check_path(path: Path) -> Path:
    """``path`` if it names a Parquet file (``.parquet``), else :class:`lcw.errors.SweepError`."""
    path = Path(path)
    if path.suffix != ".parquet":
        raise SweepError(f"a sweep table is a Parquet file: its name ends in .parquet, got {path}")
    return path
