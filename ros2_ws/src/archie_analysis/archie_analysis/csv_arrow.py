"""A table's CSV rows built in Arrow: each column's texts as an Arrow string array (the texts
tables._cells gives: ints as digits, bools True/False, floats as repr, NaN empty), the rows
joined by Arrow's element-wise join and written as one buffer. The same bytes as csv.writer
writes when no field needs quoting (tables.Table.write_csv checks that), without a Python
string per cell (about half the CSV time of a 60 s bag)."""
from __future__ import annotations

import hashlib

import numpy as np

from .tables import ARROW_MIN, ARROW_MAX, _cell, float_texts

MEMO_MIN = 64         # rows: shorter float columns are formatted without looking them up


def _float_texts(pa, pc, vals: np.ndarray):
    """tables.float_texts of a float64 array as an Arrow string array."""
    if len(vals) < 256:
        return pa.array(float_texts(vals), pa.string())
    vals = np.ascontiguousarray(vals, dtype=np.float64)
    out = pc.cast(pa.array(vals, type=pa.float64()), pa.string())
    with np.errstate(invalid="ignore"):
        mag = np.abs(vals)
        fast = ((mag >= ARROW_MIN) & (mag < ARROW_MAX)) | (vals == 0)
        integral = fast & (vals == np.floor(vals))
    if integral.any():                                            # '12' -> '12.0', '-0' -> '-0.0'
        out = pc.if_else(pa.array(integral), pc.binary_join_element_wise(out, ".0", ""), out)
    slow = ~fast                                                  # tiny, huge, inf, NaN: repr
    if slow.any():
        texts = ["" if v == "nan" else v for v in map(float.__repr__, vals[slow].tolist())]
        out = pc.replace_with_mask(out, pa.array(slow), pa.array(texts, pa.string()))
    return out


def column_texts(pa, pc, vals):
    """tables._cells(vals) as an Arrow string array."""
    if not isinstance(vals, np.ndarray):               # a column added row by row (Python values)
        kinds = set(map(type, vals))
        if kinds == {float}:
            vals = np.array(vals, dtype=np.float64)     # the same repr texts, NaN empty
        elif kinds == {int} and -2**63 <= min(vals) and max(vals) < 2**63:
            return pc.cast(pa.array(vals, pa.int64()), pa.string())
        else:
            return pa.array(list(map(_cell, vals)), pa.string())
    if vals.dtype.kind == "b":
        return pc.if_else(pa.array(vals), "True", "False")
    if vals.dtype.kind in "iu":
        return pc.cast(pa.array(vals), pa.string())
    if vals.dtype.kind != "f":
        return pa.array(list(map(str, vals.tolist())), pa.string())
    n = len(vals)
    if n > 64 and not np.any((vals == 0) & np.signbit(vals)):     # (np.unique merges -0.0 and 0.0)
        uniq, inv = np.unique(vals, return_inverse=True)
        if len(uniq) <= n // 4:                                     # few distinct values: repr each once
            texts = pa.array(["" if u != u else repr(u) for u in uniq.tolist()], pa.string())
            return texts.take(pa.array(inv.ravel()))
    return _float_texts(pa, pc, vals)


def _memo_texts(pa, pc, vals, memo: dict | None):
    """column_texts, a float column equal to one already formatted (memo) not again."""
    if memo is None or not isinstance(vals, np.ndarray) or vals.dtype.kind != "f" or len(vals) < MEMO_MIN:
        return column_texts(pa, pc, vals)
    key = ("arrow", len(vals), hashlib.blake2b(np.ascontiguousarray(vals).view(np.uint8), digest_size=16).digest())
    out = memo.get(key)
    if out is None:
        out = memo[key] = column_texts(pa, pc, vals)
    return out


def csv_rows(arrow, nums: list, texts: list[list[str]], memo: dict | None = None) -> memoryview:
    """The CSV rows (',' between fields, CR LF after each row, UTF-8) of the numeric columns
    `nums` (as Table.num holds them) followed by the text columns `texts`; arrow: tables._arrow()."""
    pa, pc = arrow
    cols = [_memo_texts(pa, pc, c, memo) for c in nums] + [pa.array(c, pa.string()) for c in texts]
    try:
        lines = _join(pa, pc, cols, pa.string())
    except (pa.ArrowInvalid, pa.ArrowCapacityError):               # over 2 GiB: 64-bit offsets
        lines = _join(pa, pc, [pc.cast(c, pa.large_string()) for c in cols], pa.large_string())
    if lines.null_count:
        raise ValueError("a CSV field is null")
    width = np.int64 if lines.type == pa.large_string() else np.int32
    offsets = np.frombuffer(lines.buffers()[1], dtype=width)[lines.offset:lines.offset + len(lines) + 1]
    return memoryview(lines.buffers()[2])[int(offsets[0]):int(offsets[-1])]


def _join(pa, pc, cols: list, text):
    """'c1,c2,...' and CR LF per row of the string arrays cols (of type text), as one array."""
    lines = pc.binary_join_element_wise(*cols, pa.scalar(",", text))
    lines = pc.binary_join_element_wise(lines, pa.scalar("", text), pa.scalar("\r\n", text))
    return lines.combine_chunks() if isinstance(lines, pa.ChunkedArray) else lines
