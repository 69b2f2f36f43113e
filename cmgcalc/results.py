"""Named result objects: every number with its unit, symbol, source and inputs.

A step's result is a frozen dataclass whose fields are :class:`Value` objects. Each field is
declared with :func:`output`, which fixes its symbol, display unit, meaning and the equation
or table it comes from; the step only supplies the number and the inputs it used.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Iterator, Mapping

from cmgcalc.units import Q_


@dataclass(frozen=True)
class Value:
    """One result: magnitude in ``unit`` with what it means and where it comes from."""

    name: str
    value: Any  # float in `unit`, bool, int, or None when undefined
    unit: str
    symbol: str
    description: str
    source: str
    inputs: tuple[str, ...] = ()
    note: str = ""

    @property
    def quantity(self):
        return Q_(self.value, self.unit or "dimensionless")

    def to(self, unit: str) -> float:
        return float(self.quantity.to(unit).magnitude)

    @property
    def defined(self) -> bool:
        return self.value is not None and not (isinstance(self.value, float) and math.isnan(self.value))

    @property
    def numeric(self) -> bool:
        return isinstance(self.value, (int, float)) and not isinstance(self.value, bool)


def reference_note(spec, text: str, joiner: str = "") -> str:
    """``joiner + text`` when the spec compares with the thesis (``design.reference: thesis``), else ''."""
    return joiner + text if spec is not None and spec.get("design.reference") == "thesis" else ""


def output(symbol: str, unit: str, description: str, source: str, kind: str = "quantity"):
    """Declare a result field (a dataclass field carrying its metadata)."""
    return dataclasses.field(metadata={"symbol": symbol, "unit": unit, "description": description,
                                       "source": source, "kind": kind})


@dataclass(frozen=True)
class StepResult:
    """Base of every step's result; subclasses declare their fields with :func:`output`."""

    step: ClassVar[str] = ""
    title: ClassVar[str] = ""

    @classmethod
    def declared(cls) -> Iterator[tuple[str, Mapping[str, Any]]]:
        for f in dataclasses.fields(cls):
            if "symbol" in f.metadata:
                yield f.name, f.metadata

    def tables(self) -> list[tuple[str, list[str], list[list[str]]]]:
        """Extra tables for the report: (title, headers, rows). None by default."""
        return []

    def values(self) -> Iterator[Value]:
        for name, _ in self.declared():
            yield getattr(self, name)

    def __getitem__(self, name: str) -> Value:
        if name not in dict(self.declared()):
            raise KeyError(name)
        return getattr(self, name)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], origin: str):
        """Rebuild a result from text written by an earlier step (``{"l": "0.97 m"}``)."""
        builder = ResultBuilder(cls)
        for name, meta in cls.declared():
            if name not in mapping:
                raise KeyError(name)
            raw = mapping[name]
            if meta["kind"] in ("flag", "text"):
                builder.set(name, raw, source=origin)
            elif raw is None:
                builder.set(name, float("nan"), meta["unit"], source=origin)
            else:
                q = Q_(raw) if isinstance(raw, str) else Q_(raw, "dimensionless")
                builder.set(name, q, source=origin)
        return builder.build()


class ResultBuilder:
    """Collects the values of one result object, converting each into its display unit."""

    def __init__(self, result_type: type[StepResult], inputs=()):
        self.result_type = result_type
        self.meta = dict(result_type.declared())
        self.values: dict[str, Value] = {}
        self.inputs = tuple(inputs)  # for values that do not name their own

    def set(self, name: str, value, unit: str | None = None, *, inputs=(), note: str = "",
            source: str | None = None) -> Value:
        """Set ``name`` to ``value`` given in ``unit`` (or a pint quantity, or a bool)."""
        meta = self.meta[name]
        display = meta["unit"]
        if meta["kind"] == "text":
            number = str(value)
        elif meta["kind"] == "flag" or isinstance(value, bool):
            number = bool(value)
        elif value is None:
            number = float("nan")
        else:
            q = value if hasattr(value, "units") else Q_(float(value), unit or "dimensionless")
            number = float(q.to(display or "dimensionless").magnitude)
        item = Value(name=name, value=number, unit=display, symbol=meta["symbol"],
                     description=meta["description"], source=source or meta["source"],
                     inputs=tuple(inputs) or self.inputs, note=note)
        self.values[name] = item
        return item

    def build(self, **extra) -> StepResult:
        missing = set(self.meta) - set(self.values)
        if missing:
            raise AssertionError(f"{self.result_type.__name__} lacks {sorted(missing)}")
        return self.result_type(**self.values, **extra)
