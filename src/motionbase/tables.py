"""Column tables: write CSV/JSON whole or not at all, print readable text tables."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["first_nonfinite", "column_unit", "write_table", "format_table", "write_text_atomic",
           "atomic_output", "read_csv_columns", "read_text"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A hidden temporary file beside ``path`` to write; renamed to ``path`` when the block
    ends, removed if it fails, so ``path`` is never half-written. Errors name ``path``, the
    user's file, never the temporary one."""
    path = Path(path)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    except OSError as exc:
        raise OSError(f"{path}: cannot write here ({exc.strerror or exc})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a written file gets the usual mode
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OSError(f"{path}: cannot write ({exc.strerror or exc})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (never half-written)."""
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8", newline="")


def _table_text(columns: Mapping[str, np.ndarray], fmt: str) -> str:
    names = list(columns)
    data = [np.asarray(columns[n], float) for n in names]
    if fmt == "json":
        return json.dumps({n: d.tolist() for n, d in zip(names, data, strict=True)}) + "\n"
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for row in zip(*data, strict=True):
        w.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def write_table(path: str | Path, columns: Mapping[str, np.ndarray]) -> None:
    """Write columns to ``FILE.csv`` (one header row) or ``FILE.json`` (name -> list)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".json"):
        raise ValueError(f"{path}: output must end in .csv or .json")
    if not path.parent.exists():
        raise ValueError(f"{path}: folder {path.parent} does not exist")
    write_text_atomic(path, _table_text(columns, suffix[1:]))


_LENGTHS = ("h", "q", "surge", "sway", "heave", "x", "y", "z")
_ANGLES = ("phi", "psi", "alpha", "beta", "roll", "pitch", "yaw")


def column_unit(name: str) -> str:
    """The unit of a table column by its name: ``t`` s; poses and legs (``h``, ``q1``: m;
    ``phi``, ``alpha1``: rad) with ``d``/``dd`` prefixes per s and per s^2; forces (``f1``,
    ``f1_noc``, the differences ``df1``) N; other columns: no unit."""
    base = name.split("_")[0]
    if base == "t":
        return "s"
    if base.lstrip("d").startswith("f") and base.lstrip("d")[1:].isdigit():
        return "N"
    k = 0
    while base.startswith("d") and not any(base == a or (base.startswith(a) and base[len(a):].isdigit())
                                           for a in _LENGTHS + _ANGLES):
        base, k = base[1:], k + 1
    stem = base.rstrip("0123456789")
    unit = "m" if stem in _LENGTHS else ("rad" if stem in _ANGLES else "")
    if not unit:
        return ""
    return unit + ("" if k == 0 else ("/s" if k == 1 else "/s^2"))


def format_table(columns: Mapping[str, np.ndarray], digits: int = 6,
                 units: bool | Mapping[str, str] = True) -> str:
    """A text table with a header row: columns right-aligned, at least two spaces apart, the unit
    in brackets after each name (:func:`column_unit`, or ``units[name]`` where ``units`` is a mapping:
    the machine's own, e.g. a crank's rad and N m), so every row splits by white space into as many
    fields as the header (text cells, e.g. names, are written as they are)."""
    names = list(columns)
    given = units if isinstance(units, Mapping) else {}

    def unit(n: str) -> str:
        return given[n] if n in given else column_unit(n)

    heads = [f"{n}[{unit(n)}]" if units and unit(n) else n for n in names]

    def cell(v) -> str:
        number = isinstance(v, (int, float, np.number)) and not isinstance(v, bool)
        return f"{v:.{digits}g}" if number else str(v)

    cells = [[cell(v) for v in (columns[n].tolist() if isinstance(columns[n], np.ndarray) else columns[n])]
             for n in names]
    widths = [max([len(h)] + [len(c) for c in col]) for h, col in zip(heads, cells, strict=True)]
    lines = ["  ".join(f"{h:>{w}}" for h, w in zip(heads, widths, strict=True))]
    for row in zip(*cells, strict=True):
        lines.append("  ".join(f"{c:>{w}}" for c, w in zip(row, widths, strict=True)))
    return "\n".join(lines)


def first_nonfinite(columns: Sequence[tuple[Sequence[str], np.ndarray]]) -> tuple[int, str] | None:
    """The first NaN or infinite cell (row from 1, column name) of column groups ``(names, array
    (N, len(names)))`` taken row by row, or ``None``: messages name the column, not the group."""
    best = None
    for names, a in columns:
        a = np.asarray(a, float).reshape(np.shape(a)[0], -1)
        bad = ~np.isfinite(a)
        if bad.any():
            r = int(np.argmax(bad.any(axis=1)))
            c = int(np.argmax(bad[r]))
            if best is None or r + 1 < best[0]:
                best = (r + 1, names[c])
    return best


def read_text(path: str | Path, what: str = "file") -> str:
    """UTF-8 text of ``path``; ``ValueError`` saying "<path>: <what> not found" or "cannot read"."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ValueError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc})") from None


def read_toml(path: str | Path, what: str = "file") -> dict:
    """The TOML document at ``path``; ``ValueError`` naming ``path`` when it is missing,
    unreadable or not valid TOML."""
    import tomllib

    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML ({exc})") from None


def read_csv_columns(path: str | Path, required: Sequence[str] = (), words: Sequence[str] = ()
                     ) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header row; raise ``ValueError`` naming the row or column. Columns
    named in ``words`` are not read (they may hold words: ``telemetry decode``'s ``dropped``)."""
    path = Path(path)
    text = read_text(path)
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{path}: empty file")
    header = [c.strip() for c in rows[0]]
    missing = [c for c in required if c not in header]
    if missing:
        raise ValueError(f"{path}: missing column(s) {', '.join(missing)} (header: {','.join(header)})")
    if len(rows) == 1:
        raise ValueError(f"{path}: no data rows after the header")
    duplicated = sorted({c for c in header if header.count(c) > 1})
    if duplicated:
        raise ValueError(f"{path}: column {duplicated[0]!r} appears more than once in the header")
    values = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=1):
        if len(row) != len(header):
            raise ValueError(f"{path}: row {i}: expected {len(header)} values, got {len(row)}")
        for j, cell in enumerate(row):
            if header[j] in words:
                continue
            try:
                values[i - 1, j] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: row {i}, column {header[j]}: not a number: {cell!r}") \
                    from None
    return {name: values[:, j] for j, name in enumerate(header) if name not in words}
