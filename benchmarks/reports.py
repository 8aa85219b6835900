"""CSV reports with a fixed schema: explicit dtypes, sorted key columns, atomic writes.

A :class:`Schema` names every column with its dtype and which columns form the key of a
row (one row per scenario x allocator x solver x settings). :func:`write_report` checks a
table against it, sorts by the keys and replaces the file atomically (write to a temporary
file in the same folder, then rename), so a crash never leaves half a report; the file
gets the permissions the user's umask gives a new file (0644 under umask 022), as if it
had been opened directly. Rows of an existing report whose key is not recomputed are kept
(:func:`merge_rows`), which is what makes runs resumable. :func:`check_writable` (from
:mod:`footforce.files`, which also writes atomically) finds an output folder or file that
cannot be written before a job starts, without creating it.
:func:`read_existing` and :func:`this_call` are a resumable run's two ends (the keys to
skip, the rows a call asked for marked :data:`CACHED`); :func:`describe_failures` is the
``error`` text of a row whose problems did not all solve.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from footforce.errors import ReportError
from footforce.files import check_writable, ensure_folder, write_atomic  # noqa: F401 (the reports' file helpers, here too)


#: the column ``run_energy`` and ``run_timing`` add to the rows they return (not written):
#: the row was in the report already, not computed by this call
CACHED = "cached"


def _key_value(value):
    """A key column's value as a set member: NaN (never equal to itself) as None."""
    return None if isinstance(value, float) and value != value else value


@dataclass(frozen=True)
class Schema:
    """Column -> pandas dtype, and the key columns (sorted on, unique per row)."""

    columns: dict[str, str]
    keys: tuple[str, ...]

    def conform(self, table: pd.DataFrame) -> pd.DataFrame:
        """The table with exactly the schema's columns and dtypes, sorted by the keys."""
        missing = [c for c in self.columns if c not in table.columns]
        if missing:
            raise ReportError(f"report is missing columns {missing}; it has {list(table.columns)}")
        out = table[list(self.columns)].astype(self.columns)
        return out.sort_values(list(self.keys), kind="stable").reset_index(drop=True)

    def key_of(self, row: dict) -> tuple:
        """The key of a row given as a dict, as :func:`key_set` lists them (a NaN key
        value, e.g. ``torque_limit_Nm`` of the robot's own limits, as None: NaN != NaN)."""
        return tuple(_key_value(row[k]) for k in self.keys)

    def keys_of(self, table: pd.DataFrame) -> list[tuple]:
        """The key of each row of ``table``, in order, as :meth:`key_of` gives them."""
        return [tuple(map(_key_value, key)) for key in
                table[list(self.keys)].astype(object).itertuples(index=False, name=None)]

    def empty(self) -> pd.DataFrame:
        """A table with no rows and the schema's dtypes."""
        return pd.DataFrame({c: pd.Series(dtype=d) for c, d in self.columns.items()})


def write_report(table: pd.DataFrame, path: str | Path, schema: Schema) -> Path:
    """Write ``table`` conformed to ``schema`` to ``path`` atomically (the text of
    ``to_csv(index=False)``, written by :func:`csv_text`)."""
    text = csv_text(schema.conform(table))
    return write_atomic(path, lambda tmp: Path(tmp).write_text(text))


def csv_text(table: pd.DataFrame) -> str:
    """The text ``table.to_csv(index=False)`` writes, for the schemas' dtypes (float64,
    int64, bool, string), several times faster on large tables: each column's distinct
    values formatted once (floats by their shortest repr, as pandas, told apart by their
    bits so that -0.0 stays -0.0; NaN and missing text as empty cells; text quoted as the
    csv module quotes it, pandas' writer: minimal, double quotes) and gathered per row,
    the rows joined as text."""
    columns = [_cells(table[c]) for c in table.columns]
    if len(columns) == 1:  # the csv module writes a row's only empty cell as ""
        columns[0] = ['""' if cell == "" else cell for cell in columns[0]]
    header = ",".join(_quoted([str(c) for c in table.columns]))
    return "\n".join([header, *map(",".join, zip(*columns))]) + "\n"


def _cells(column: pd.Series) -> list[str]:
    """A column's cells as text: its distinct values (by bits for floats) formatted
    once, then gathered; "" for NaN and missing values (pandas' ``na_rep``)."""
    if column.dtype.kind == "f":
        values = column.to_numpy(dtype=np.float64)
        bits, codes = np.unique(values.view(np.int64), return_inverse=True)
        distinct = bits.view(np.float64)
        texts = [repr(v) for v in distinct.tolist()]
        for k in np.flatnonzero(np.isnan(distinct)).tolist():
            texts[k] = ""
    else:
        codes, distinct = pd.factorize(column)  # missing values: code -1
        texts = [str(v) for v in distinct.tolist()]
        if column.dtype.kind not in "biu":  # text: quoted where the csv module quotes
            texts = _quoted(texts)
        texts.append("")
    return np.array(texts, dtype=object)[codes].tolist()


def _quoted(texts: list[str]) -> list[str]:
    """Each text as the csv module writes it in a row of several cells (quoted where it
    holds a comma, a quote or a line break)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    cells = []
    for text in texts:
        writer.writerow((text, ""))
        cells.append(buffer.getvalue()[:-2])  # without the empty cell's "," and "\n"
        buffer.seek(0)
        buffer.truncate()
    return cells


def read_report(path: str | Path, schema: Schema) -> pd.DataFrame:
    """An existing report conformed to ``schema``, or an empty table if there is none."""
    path = Path(path)
    if not path.exists():
        return schema.empty()
    strings = [c for c, d in schema.columns.items() if d in ("string", "str")]
    try:  # an empty text cell (e.g. no error) reads back as "", not as missing
        table = pd.read_csv(path, dtype=dict.fromkeys(strings, "string"), keep_default_na=False,
                            na_values={c: ["", "NaN", "nan"] for c in schema.columns if c not in strings})
    except (OSError, ValueError) as exc:
        raise ReportError(f"cannot read report {str(path)!r}: {exc}") from exc
    return schema.conform(table)


def merge_rows(existing: pd.DataFrame, new: pd.DataFrame, schema: Schema) -> pd.DataFrame:
    """Rows of ``new`` replace rows of ``existing`` with the same key; the rest are kept."""
    if existing.empty:
        return schema.conform(new)
    if new.empty:
        return schema.conform(existing)
    new = schema.conform(new)
    keys = list(schema.keys)
    stale = existing.set_index(keys).index.isin(new.set_index(keys).index)
    return schema.conform(pd.concat([existing[~stale], new], ignore_index=True))


def key_set(table: pd.DataFrame, schema: Schema) -> set[tuple]:
    """The keys present in a table, as tuples (for skipping done rows)."""
    return set(schema.keys_of(table))


def read_existing(path: Path | None, schema: Schema, rerun: bool) -> tuple[pd.DataFrame, set]:
    """The rows already in a report (none without ``path``), and the keys to skip
    (none with ``rerun``)."""
    existing = read_report(path, schema) if path is not None else schema.empty()
    return existing, (set() if rerun else key_set(existing, schema))


def this_call(table: pd.DataFrame, schema: Schema, asked: Iterable[tuple], done: set) -> pd.DataFrame:
    """The rows of ``table`` whose key a call ``asked`` for, in the report's order, with
    the column :data:`CACHED`: True where the row was in the report already (``done``)."""
    asked = set(asked)
    keys = schema.keys_of(table)
    mine = np.array([k in asked for k in keys], dtype=bool)
    rows = table.loc[mine].reset_index(drop=True)
    rows[CACHED] = np.array([k in done for k, m in zip(keys, mine) if m], dtype=bool)
    return rows


def describe_failures(status: Sequence, reasons: list[str], t: np.ndarray | None = None) -> str:
    """"k of n not solved; first at ...: status: reason" ("" when all are solved: OPTIMAL,
    or INADMISSIBLE -- the equilibrium met, a constraint broken, which the violation
    columns report); a status None is a problem whose call raised. ``t``: sample times
    [s], else indices."""
    bad = [k for k, s in enumerate(status) if s is None or not s.solved]
    if not bad:
        return ""
    k = bad[0]
    when = f"t = {t[k]:.3f} s" if t is not None else f"problem {k}"
    label = status[k].value if status[k] is not None else "error"
    return f"{len(bad)} of {len(status)} not solved; first at {when}: {label}: {reasons[k] or 'no reason given'}"
