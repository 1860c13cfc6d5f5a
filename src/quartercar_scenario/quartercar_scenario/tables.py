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


# What `simulate` and `metrics` print by default, the figures a reader compares first; --all or --json: every one.
HEADLINE = ("rise_time_s", "settling_time_s", "overshoot_pct", "peak_body_displacement_m",
            "weighted_rms_body_accel_mps2", "max_suspension_travel_m", "peak_tire_unloading_n", "rms_force_n",
            "peak_force_n", "steps", "sim_time_s", "wall_time_s")
# Shown by default too, but only when a figure is not its healthy value: what went wrong is never hidden.
HEALTHY = {"wheel_lift_off": False, "travel_beyond_limit": False, "linear_model_valid": True, "diverged": False,
           "controller_timeouts": 0, "controller_switches": 0, "fallback_spans": 0, "fallback_time_s": 0.0,
           "road_stale_spans": 0, "road_stale_time_s": 0.0, "foreign_messages": 0, "duplicate_answers": 0,
           "late_answers": 0,
           "rejected_forces": 0, "clamped_forces": 0}


def summary_lines(metrics: dict, skip: tuple[str, ...] = ()) -> list[str]:
    """The headline metrics, any unhealthy figure, the least recorded topic if one lacks messages, the status,
    and a count of the metrics left out."""
    shown = {k: metrics[k] for k in HEADLINE if k in metrics and k not in skip}
    shown.update({k: metrics[k] for k, healthy in HEALTHY.items() if metrics.get(k, healthy) not in (healthy, None)})
    fractions = {topic: share for topic, share in (metrics.get("recorded_fraction") or {}).items() if share is not None}
    if fractions and min(fractions.values()) < 1:
        topic = min(fractions, key=fractions.get)
        shown["recorded_fraction"] = f"{fmt(fractions[topic], 6)} ({topic}, the least recorded topic)"
    for key in ("message", "status"):
        if key in metrics and key not in skip:
            shown[key] = metrics[key]
    hidden = len([k for k in metrics if k not in shown and k not in skip])
    return metric_lines(shown) + ([f"  ({hidden} more: --all, or --json)"] if hidden else [])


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
