"""The sweep's table as CSV and Parquet without pandas: the bytes pandas' ``to_csv`` wrote, and
a Parquet file that ``pandas.read_parquet`` reads as the same DataFrame (tests hold both).

pandas cost a sweep 0.4-0.6 s of import (on this project's 2-core machine), paid again by the
client of every Dask sweep while its workers simulate; the table has one row per run and
needs none of it. The rules are pandas' own, for a DataFrame made from the rows (dicts) with
the summary's columns: per column, a key that is missing or a None is a missing value; plain
ints (not bools) stay ints, unless a value is missing or a float (then every value is a
float, as float64); bools stay bools unless one is missing; anything else is text (each value
``str()``, in CSV) with the missing values empty.
"""
from __future__ import annotations

import csv
import io
import math

INT, FLOAT, BOOL, TEXT = "int", "float", "bool", "text"


_MISSING = object()      #: a row without the key


def _absent(v) -> bool:
    return v is None or v is _MISSING or (type(v) is float and math.isnan(v))


def _kind(values) -> str:
    present = [v for v in values if not _absent(v)]
    missing = len(present) < len(values)
    if present and all(type(v) is bool for v in present):
        return TEXT if missing else BOOL
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return FLOAT if missing or any(not isinstance(v, int) for v in present) else INT
    if not present and values:          # nothing: object if every row said None, else float64 (NaN)
        return TEXT if all(v is None for v in values) else FLOAT
    return TEXT


def columns(rows: list[dict], names) -> list[tuple[str, str, list]]:
    """(name, kind, values) per column; missing values are None (NaN in a float column)."""
    out = []
    for name in names:
        values = [r.get(name, _MISSING) for r in rows]
        kind = _kind(values)
        if kind == FLOAT:
            values = [math.nan if _absent(v) else float(v) for v in values]
        else:
            values = [None if v is _MISSING else v for v in values]
        out.append((name, kind, values))
    return out


def _csv_cell(kind, v):
    if v is None or (type(v) is float and math.isnan(v)):
        return ""
    if kind == FLOAT:
        return repr(float(v))
    return str(v)


def to_csv(rows: list[dict], names) -> bytes:
    cols = columns(rows, names)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(names))
    for k in range(len(rows)):
        w.writerow([_csv_cell(kind, values[k]) for _, kind, values in cols])
    return buf.getvalue().encode("utf-8")


def to_parquet(rows: list[dict], names) -> bytes:
    """The table as Parquet (pyarrow, imported here: ImportError without it)."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    types = {INT: pa.int64(), FLOAT: pa.float64(), BOOL: pa.bool_()}
    arrays = []
    for _, kind, values in columns(rows, names):
        if kind == TEXT:
            values = [None if _absent(v) else v for v in values]
            present = [v for v in values if v is not None]
            if not present:
                arrays.append(pa.array(values, type=pa.null()))
            elif all(type(v) is bool for v in present):        # bools with a missing one
                arrays.append(pa.array(values, type=pa.bool_()))
            else:
                arrays.append(pa.array([None if v is None else str(v) for v in values], type=pa.large_string()))
        else:
            arrays.append(pa.array(values, type=types[kind], from_pandas=True))
    table = pa.Table.from_arrays(arrays, names=list(names))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()
