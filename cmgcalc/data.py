"""Bundled data tables and example specs, loaded through ``importlib.resources``.

Tables are CSV files whose numeric column headers carry their unit in brackets
(``stature [m]``); every table has a ``source`` column. A user may pass a path to a CSV of
the same layout instead of a bundled name.
"""

from __future__ import annotations

import csv
import hashlib
import io
import re
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

from cmgcalc.units import Q_

_HEADER = re.compile(r"^\s*(?P<name>[^\[]+?)\s*(\[(?P<unit>[^\]]*)\])?\s*$")


class DataError(ValueError):
    """A table that cannot be read or lacks what cmgcalc needs from it."""


def data_root():
    """The folder holding the bundled tables: inside the installed package, or the
    repository's top-level ``data/`` when running from a source checkout."""
    packaged = resources.files("cmgcalc") / "data"
    if packaged.is_dir():
        return packaged
    source_tree = Path(__file__).resolve().parent.parent / "data"
    if source_tree.is_dir():
        return source_tree
    raise DataError("cmgcalc's data folder is missing: reinstall the package")


@dataclass(frozen=True)
class Column:
    name: str
    unit: str | None  # None: a text column


@dataclass(frozen=True)
class Table:
    """A parsed table: text cells stay strings, unit columns become floats in that unit."""

    name: str
    columns: tuple[Column, ...]
    rows: tuple[dict, ...]
    sha256: str

    def unit(self, column: str) -> str | None:
        for col in self.columns:
            if col.name == column:
                return col.unit
        raise KeyError(column)

    def quantity(self, row: dict, column: str):
        return Q_(row[column], self.unit(column))


def _read_text(name: str) -> tuple[str, str]:
    path = Path(name)
    if path.suffix == ".csv" and path.is_file():
        return str(path), path.read_text(encoding="utf-8")
    resource = data_root().joinpath(*name.split("/"))
    if not name.endswith(".csv"):
        resource = data_root().joinpath(*(name + ".csv").split("/"))
    if not resource.is_file():
        raise DataError(f"no bundled table named {name!r} and no CSV file at that path")
    return name, resource.read_text(encoding="utf-8")


def parse_table(name: str, text: str) -> Table:
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith("#")]
    reader = csv.reader(io.StringIO("\n".join(lines)))
    try:
        header = next(reader)
    except StopIteration:
        raise DataError(f"table {name}: empty") from None
    columns = []
    for cell in header:
        match = _HEADER.match(cell)
        if not match:
            raise DataError(f"table {name}: cannot read header cell {cell!r}")
        unit = match.group("unit")
        if unit is not None:
            try:
                Q_(1, unit or "dimensionless")
            except Exception as exc:
                raise DataError(f"table {name}: column {cell!r} has an unknown unit: {exc}") from None
        columns.append(Column(match.group("name"), unit if unit is not None else None))
    if "source" not in {c.name for c in columns}:
        raise DataError(f"table {name}: every table needs a 'source' column")
    rows = []
    for lineno, cells in enumerate(reader, start=2):
        if len(cells) != len(columns):
            raise DataError(f"table {name}, row {lineno}: {len(cells)} cells for {len(columns)} columns")
        row = {}
        for col, cell in zip(columns, cells):
            cell = cell.strip()
            if col.unit is None:
                row[col.name] = cell
            elif cell == "":
                row[col.name] = float("nan")
            else:
                try:
                    row[col.name] = float(cell)
                except ValueError:
                    raise DataError(
                        f"table {name}, row {lineno}, column {col.name!r}: expected a number, got {cell!r}"
                    ) from None
        rows.append(row)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return Table(name=name, columns=tuple(columns), rows=tuple(rows), sha256=digest)


@lru_cache(maxsize=None)
def _cached_table(name: str) -> Table:
    label, text = _read_text(name)
    return parse_table(label, text)


_recorders: list[dict[str, str]] = []


def load_table(name: str) -> Table:
    """Load a bundled table by name (``"anthropometry"``) or a user's CSV by path."""
    table = _cached_table(name)
    for used in _recorders:
        used[table.name] = table.sha256
    return table


@contextmanager
def recording():
    """Collect ``{table name: sha256}`` of every table loaded inside the block."""
    used: dict[str, str] = {}
    _recorders.append(used)
    try:
        yield used
    finally:
        _recorders.remove(used)


def example_names() -> list[str]:
    folder = data_root() / "examples"
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def example_text(name: str) -> str:
    resource = data_root() / "examples" / f"{name}.yaml"
    if not resource.is_file():
        raise DataError(f"no bundled example {name!r}; available: {', '.join(example_names())}")
    return resource.read_text(encoding="utf-8")
