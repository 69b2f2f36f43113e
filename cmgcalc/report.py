"""Rendering a run: terminal tables, JSON, YAML (chainable spec + results) and Markdown."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import yaml

from cmgcalc import __version__
from cmgcalc.spec import quantity_to_text
from cmgcalc.units import Q_, format_magnitude, pretty_unit, quantity_string


def _plain(value):
    """A JSON/YAML-safe number: NaN and infinities become None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _json_quantity(value):
    if isinstance(value, dict):
        return {k: _json_quantity(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_json_quantity(v) for v in value]
    if hasattr(value, "units"):
        return {"value": _plain(float(value.magnitude)), "unit": f"{value.units:~}"}
    return value


def requirements_data(spec, as_text=True):
    out = []
    for r in spec.requirements:
        item = {"id": r.id, "quantity": r.quantity}
        if r.description:
            item["description"] = r.description
        for key in ("min", "max", "equals"):
            limit = getattr(r, key)
            if limit is not None:
                item[key] = quantity_to_text(limit) if as_text else _json_quantity(limit)
        if r.source:
            item["source"] = r.source
        out.append(item)
    return out


def to_json(spec, run) -> str:
    """``{"cmgcalc": version, "spec": {...}, "results": {step: {name: {value, unit, ...}}}}``."""
    spec_data = {s: {k: _json_quantity(v) for k, v in vals.items()} for s, vals in spec.resolved().items()}
    if spec.scenarios:
        spec_data["scenarios"] = _json_quantity(list(spec.scenarios))
    if spec.requirements:
        spec_data["requirements"] = requirements_data(spec, as_text=False)
    results = {}
    for step, result in run.results.items():
        results[step] = {v.name: {"value": _plain(v.value), "unit": v.unit, "symbol": v.symbol,
                                  "source": v.source, **({"note": v.note} if v.note else {})}
                         for v in result.values()}
    doc = {"cmgcalc": __version__, "spec": spec_data, "results": results}
    if run.warnings:
        doc["warnings"] = run.warnings
    return json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def to_yaml(spec, run) -> str:
    """The resolved spec plus its results as unit strings: a valid SPEC for the next step."""
    doc = spec.as_text()
    if spec.requirements:
        doc["requirements"] = requirements_data(spec)
    doc["results"] = {
        step: {v.name: (v.value if not v.numeric else
                        None if _plain(v.value) is None else quantity_string(v.value, v.unit))
               for v in result.values()}
        for step, result in run.results.items()}
    doc["cmgcalc"] = {"version": __version__, "spec_sha256": spec.digest()}
    header = "# Written by cmgcalc: the resolved spec and its results; feed it to the next step.\n"
    return header + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


def _rows(result):
    for v in result.values():
        source = v.source + (f" — {v.note}" if v.note else "")
        yield v.description, v.symbol, format_magnitude(v.value), pretty_unit(v.unit), source


def to_markdown(spec, run, verdicts=None) -> str:
    lines = [f"# cmgcalc {__version__} — {spec.source}", ""]
    for step, result in run.results.items():
        origin = " (from the input's results)" if step in run.reused else ""
        lines += [f"## {result.title}{origin}", "",
                  "| quantity | symbol | value | unit | source |", "|---|---|---:|---|---|"]
        for row in _rows(result):
            lines.append("| " + " | ".join(markdown_cell(c) for c in row) + " |")
        lines.append("")
        for title, headers, rows in result.tables():
            lines += [f"### {title}", "", "| " + " | ".join(headers) + " |",
                      "|" + "---|" * len(headers)]
            lines += ["| " + " | ".join(markdown_cell(c) for c in row) + " |" for row in rows]
            lines.append("")
    if verdicts is not None:
        lines += ["## Requirements", "", markdown_verdicts(verdicts), ""]
    for w in run.warnings:
        lines.append(f"> warning: {w}")
    return "\n".join(lines).rstrip() + "\n"


def markdown_cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(headers, rows) -> str:
    lines = ["| " + " | ".join(markdown_cell(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(markdown_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def markdown_verdicts(verdicts) -> str:
    lines = ["| id | quantity | value | limit | margin | verdict |", "|---|---|---:|---|---:|---|"]
    for v in verdicts:
        value = f"{format_magnitude(v.value.value)} {pretty_unit(v.value.unit)}".strip()
        lines.append(f"| {v.requirement.id} | {v.requirement.quantity} | {value} | {_limits(v)} | {_relative(v)} | "
                     f"{'pass' if v.passed else 'FAIL'} |")
    return "\n".join(lines)


def _limit_text(limit, unit: str) -> str:
    """A limit in the result's unit, as people read it: ``0.615 N·m·s/rad``."""
    q = limit if hasattr(limit, "units") else Q_(limit, "dimensionless")
    try:
        q = q.to(unit or "dimensionless")
    except Exception:  # noqa: BLE001 - shown as given
        return str(quantity_to_text(limit))
    return f"{format_magnitude(float(q.magnitude))} {pretty_unit(unit)}".strip()


def _limits(v) -> str:
    parts = []
    if v.requirement.min is not None:
        parts.append(f"≥ {_limit_text(v.requirement.min, v.value.unit)}")
    if v.requirement.max is not None:
        parts.append(f"≤ {_limit_text(v.requirement.max, v.value.unit)}")
    if v.requirement.equals is not None:
        parts.append(f"= {yaml.safe_dump(v.requirement.equals).splitlines()[0]}")
    return ", ".join(parts)


def _relative(v) -> str:
    if v.relative is None:
        return "—"
    if not math.isfinite(v.relative):
        return format_magnitude(v.margin)
    return f"{v.relative:+.1%}"


def print_tables(console, run) -> None:
    from rich.markup import escape
    from rich.table import Table

    for step, result in run.results.items():
        origin = " [dim](from the input's results)[/dim]" if step in run.reused else ""
        table = Table(title=f"{result.title}{origin}", title_justify="left", show_lines=False)
        for col, kw in (("quantity", {}), ("symbol", {}), ("value", {"justify": "right"}),
                        ("unit", {}), ("source", {"overflow": "fold"})):
            table.add_column(col, **kw)
        for row in _rows(result):
            table.add_row(*(escape(str(c)) for c in row))
        console.print(table)
        for title, headers, rows in result.tables():
            extra = Table(title=title, title_justify="left")
            for h in headers:
                extra.add_column(escape(h), overflow="fold")
            for row in rows:
                extra.add_row(*(escape(str(c)) for c in row))
            console.print(extra)


def print_verdicts(console, verdicts) -> None:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="Requirements", title_justify="left")
    for col in ("id", "quantity", "value", "limit", "margin", "verdict", "step source"):
        table.add_column(col, overflow="fold")
    for v in verdicts:
        verdict = "[green]pass[/green]" if v.passed else "[bold red]FAIL[/bold red]"
        table.add_row(escape(v.requirement.id), v.requirement.quantity,
                      escape(f"{format_magnitude(v.value.value)} {pretty_unit(v.value.unit)}".strip()),
                      escape(_limits(v)), _relative(v), verdict, escape(v.value.source))
    console.print(table)


def publish(tmp, path) -> None:
    """Give a finished temporary file the usual permissions and move it into place."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp, 0o666 & ~mask)
    os.replace(tmp, path)


def write_atomic(path: Path, text: str, protect=()) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename; never onto an input."""
    path = Path(path)
    for p in protect:
        if p is not None and Path(p).exists() and path.exists() and os.path.samefile(p, path):
            raise FileExistsError(f"refusing to overwrite the input spec {p}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
