"""Plain-text and markdown tables of metric dicts (None prints as '-')."""
from __future__ import annotations


def fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def metric_lines(metrics: dict, skip: tuple[str, ...] = ()) -> list[str]:
    """`  name   value` per metric; a dict (recorded_fraction: topic -> value) as one indented line per key."""
    lines = []
    for key, value in metrics.items():
        if key in skip:
            continue
        if isinstance(value, dict):
            lines.append(f"  {key}")
            lines += [f"    {name:26s} {fmt(item, 6)}" for name, item in value.items()]
        else:
            lines.append(f"  {key:28s} {fmt(value, 6)}")
    return lines


def text_table(rows: list[dict], columns: list[str], headers: list[str] | None = None) -> str:
    headers = headers or columns
    cells = [[fmt(row.get(c)) for c in columns] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h) for i, h in enumerate(headers)]
    line = lambda items: "  ".join(item.rjust(w) if i else item.ljust(w)
                                   for i, (item, w) in enumerate(zip(items, widths)))
    return "\n".join([line(headers), line(["-" * w for w in widths]), *(line(r) for r in cells)])


def markdown_table(rows: list[dict], columns: list[str], headers: list[str] | None = None) -> str:
    headers = headers or columns
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(fmt(row.get(c)) for c in columns) + " |" for row in rows]
    return "\n".join(out)
