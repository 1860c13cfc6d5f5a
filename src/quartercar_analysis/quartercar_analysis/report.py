"""The study report: tables (md, csv, json) and plots from recorded runs. No ROS imports."""
from __future__ import annotations

import base64
import csv
import html
import itertools
import json
import math
import os
import re
import textwrap

import matplotlib
import numpy as np

matplotlib.use("Agg")  # files only; no display on CI
import matplotlib.pyplot as plt
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from quartercar_analysis.recording_metrics import RunData
from quartercar_controller import built_in

# One colour per built-in controller, no two alike (tab10's cyan reads as a second blue next to PI: the LQR is
# black), in the order the study shows them. A controller not listed comes after them, with a colour of its own.
CONTROLLER_COLORS = {
    "passive": ("tab:gray", "-"),
    "p": ("tab:orange", "-"),
    "pi": ("tab:blue", "-"),
    "pid": ("tab:green", "-"),
    "report_pid": ("tab:pink", "-"),
    "skyhook": ("tab:red", "-"),
    "groundhook": ("tab:olive", "-"),
    "hybrid": ("tab:purple", "-"),
    "lqr": ("black", "-"),
    "lq_preview": ("navy", "--"),
    "mpc": ("tab:cyan", "-"),
}
RUN_STYLES = {"passive 1500 N": ("passive, 1500 N", "tab:brown", ":")}  # study runs named other than a controller


def built_in_controllers() -> tuple[str, ...]:
    """Every built-in controller (its entry point), in CONTROLLER_COLORS' order, then any other by name."""
    order = list(CONTROLLER_COLORS)
    return tuple(sorted(built_in.names(), key=lambda name: (order.index(name) if name in order else len(order), name)))


def controller_styles() -> dict[str, tuple[str, str, str]]:
    """(label, colour, line style) of every built-in controller, its label from its Parameters' defaults; a
    controller without a listed colour gets none here (line_styles gives it one no other line has)."""
    return {**{name: (built_in.label(name), *CONTROLLER_COLORS.get(name, (None, "-")))
               for name in built_in_controllers()}, **RUN_STYLES}


CONTROLLER_STYLE = controller_styles()
SPARE_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
                "tab:cyan", "black")
# Every plot is as wide as the page's column (FIGURE_WIDTH_IN * FIGURE_DPI pixels), so the page shows it at its
# own size and its text at the size it was drawn.
FIGURE_WIDTH_IN = 10.0
FIGURE_DPI = 110
PAGE_COLUMN_PX = round(FIGURE_WIDTH_IN * FIGURE_DPI)
NARROW_WIDTH_IN = 4.4  # a figure's narrow version NAME.narrow.png, which html_page shows on a phone
PHONE_MAX_PX = 600
PANEL_COLUMNS = 3
REFERENCE_STYLE = {"color": "0.55", "lw": 2.4, "alpha": 0.55}
ROAD_STYLE = {"color": "black", "lw": 1.0, "ls": "--", "alpha": 0.6}


def line_styles(names) -> dict[str, tuple[str, str, str]]:
    """(label, colour, line style) per run name: a controller's own style, else a colour no other line has."""
    names = list(dict.fromkeys(names))
    known = {name: CONTROLLER_STYLE[name] for name in names if name in CONTROLLER_STYLE}
    taken = {style[1] for style in known.values()}
    spare = itertools.cycle([c for c in SPARE_COLORS if c not in taken] or SPARE_COLORS)
    styles = {}
    for name in names:
        label, color, style = known.get(name) or (name, None, "-")
        styles[name] = (label, color or next(spare), style)
    return styles


def plot_road(road: str, runs: dict[str, RunData], directory: str, reference: str = "passive") -> list[str]:
    """Small multiples, one panel per run: its body displacement over the reference run's and the road; then its
    actuator force, and its suspension travel over the reference run's. The reference is the first run if it is
    not in runs."""
    styles = line_styles(runs)
    reference = reference if reference in runs else next(iter(runs))
    return [_plot_body_panels(road, runs, styles, reference, directory),
            _plot_force_travel(road, runs, styles, reference, directory)]


def _rows(count: int) -> int:
    return math.ceil(count / PANEL_COLUMNS)


def _panels(container, count: int, **options):
    """A grid of PANEL_COLUMNS columns with `count` panels on container (a figure or subfigure), time along x."""
    axes = container.subplots(_rows(count), PANEL_COLUMNS, squeeze=False, sharex=True, sharey=True, **options)
    for index, ax in enumerate(axes.flat):
        if index >= count:
            ax.set_visible(False)
        elif index + PANEL_COLUMNS >= count:  # the lowest panel of its column: its time axis is the one read
            ax.set_xlabel("time [s]")
            ax.xaxis.set_tick_params(labelbottom=True)
        ax.grid(alpha=0.3)
    return axes


def _draw_panels(axes, runs, styles, reference, value, road=False) -> None:
    """Each run's value(trajectory) in its own panel, over the reference run's (and the road's)."""
    base = runs[reference].trajectory
    for ax, (name, run) in zip(axes.flat, runs.items()):
        label, color, style = styles[name]
        t = run.trajectory
        if road:
            ax.plot(t.time_s, t.road_m * 1e3, **ROAD_STYLE)
        if name != reference:
            ax.plot(base.time_s, value(base), **REFERENCE_STYLE)
        ax.plot(t.time_s, value(t), color=color, ls=style, lw=1.5)
        ax.set_title(label, fontsize=9.5, color=color)


def _legend(fig, reference_label: str, road: bool) -> None:
    handles = [*([Line2D([], [], **ROAD_STYLE, label="road x3")] if road else []),
               Line2D([], [], **REFERENCE_STYLE, label=reference_label),
               Line2D([], [], color="0.25", lw=1.5, label="the run its panel names")]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=9, frameon=False)


def _plot_body_panels(road, runs, styles, reference, directory) -> str:
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 1.1 + 2.2 * _rows(len(runs))), layout="constrained")
    axes = _panels(fig, len(runs))
    _draw_panels(axes, runs, styles, reference, lambda t: t.body_displacement_m * 1e3, road=True)
    for ax in axes[:, 0]:
        ax.set_ylabel("x1 [mm]")
    _legend(fig, styles[reference][0], road=True)
    fig.suptitle(f"Body displacement x1 on the {road} road")
    return _save(fig, directory, f"body_{road}.png")


def _plot_force_travel(road, runs, styles, reference, directory) -> str:
    rows = _rows(len(runs))
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 1.6 + 2 * 1.75 * rows), layout="constrained")
    force, travel = fig.subfigures(2, 1)
    for sub, title, unit, value in ((force, "Actuator force F", "F [N]", lambda t: t.force_n),
                                    (travel, "Suspension travel x1 − x2", "x1 − x2 [mm]",
                                     lambda t: (t.body_displacement_m - t.wheel_displacement_m) * 1e3)):
        axes = _panels(sub, len(runs))
        _draw_panels(axes, runs, styles, reference, value)
        for ax in axes[:, 0]:
            ax.set_ylabel(unit)
        sub.suptitle(f"{title} on the {road} road")
    _legend(fig, styles[reference][0], road=False)
    return _save(fig, directory, f"force_travel_{road}.png")


WHEEL_STYLE = {"lw": 1.3, "ls": ":"}
AIRBORNE_STYLE = {"color": "tab:red", "alpha": 0.18, "lw": 0}


def airborne_spans(run: RunData) -> list[tuple[float, float]]:
    """(start, end) in s of each span of samples where the tire carries no load: W + kt (x3 - x2) + ct (x3' - x2')
    <= 0, the road's velocity that of the plant's first-order hold over the step ahead."""
    t, p = run.trajectory, run.params
    road_velocity = np.append(np.diff(t.road_m) / np.diff(t.time_s), 0.0) if t.time_s.size > 1 else np.zeros(1)
    load = (p.static_tire_load_n + p.tire_stiffness * (t.road_m - t.wheel_displacement_m)
            + p.tire_damping * (road_velocity - t.wheel_velocity_mps))
    edges = np.diff(np.concatenate([[0], (load <= 0.0).astype(int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    last = t.time_s.size - 1
    return [(float(t.time_s[a]), float(t.time_s[min(b, last)])) for a, b in zip(starts, ends)]


def plot_airborne(road: str, runs: dict[str, RunData], directory: str) -> str:
    """Small multiples, one panel per run: its body x1, wheel x2 and the road x3, the spans with the wheel in the
    air shaded."""
    styles = line_styles(runs)
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 1.1 + 2.2 * _rows(len(runs))), layout="constrained")
    axes = _panels(fig, len(runs))
    for ax, (name, run) in zip(axes.flat, runs.items()):
        label, color, style = styles[name]
        t = run.trajectory
        for start, end in airborne_spans(run):
            ax.axvspan(start, end, **AIRBORNE_STYLE)
        ax.plot(t.time_s, t.road_m * 1e3, **ROAD_STYLE)
        ax.plot(t.time_s, t.wheel_displacement_m * 1e3, color=color, **WHEEL_STYLE)
        ax.plot(t.time_s, t.body_displacement_m * 1e3, color=color, ls=style, lw=1.5)  # last: the panel's own run
        ax.set_title(label, fontsize=9.5, color=color)
    for ax in axes[:, 0]:
        ax.set_ylabel("height [mm]")
    handles = [Line2D([], [], **ROAD_STYLE, label="road x3"), Line2D([], [], color="0.25", **WHEEL_STYLE,
                                                                      label="wheel x2"),
               Line2D([], [], color="0.25", lw=1.5, label="body x1"), Patch(**AIRBORNE_STYLE, label="wheel in the air")]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=9, frameon=False)
    fig.suptitle(f"Body, wheel and road on the {road} road, nonlinear corner")
    return _save(fig, directory, f"airborne_{road}.png")


def plot_parameter_study(groups: dict[str, dict[str, RunData]], directory: str, notes: dict[str, str]) -> str:
    """One full-width panel per parameter set (old / each reading of §4.5), controllers overlaid."""
    # Own y scale per panel: a diverging run would flatten the stable ones.
    fig, axes = plt.subplots(len(groups), 1, figsize=(FIGURE_WIDTH_IN, 1.0 + 2.8 * len(groups)), sharex=True,
                             layout="constrained", squeeze=False)
    styles = line_styles(name for runs in groups.values() for name in runs)
    for ax, (title, runs) in zip(axes[:, 0], groups.items()):
        for name, run in runs.items():
            label, color, style = styles[name]
            t = run.trajectory
            ax.plot(t.time_s, t.body_displacement_m * 1e3, color=color, ls=style, lw=1.5,
                    label=label if ax is axes[0, 0] else None)
        if title in notes:  # lower right: a diverging run grows from the left
            ax.text(0.99, 0.04, notes[title], transform=ax.transAxes, fontsize=8.5, ha="right", va="bottom",
                    color="tab:red", bbox={"facecolor": "white", "alpha": 0.9, "edgecolor": "tab:red"})
        ax.set_title(title, fontsize=10)
        ax.set_ylabel("x1 [mm]")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.legend(loc="outside lower center", ncol=len(styles), fontsize=9, frameon=False)
    fig.suptitle("Report §4.5: body displacement on the ramp-step-ramp road, old vs new parameters")
    return _save(fig, directory, "parameter_change.png")


def plot_change_bars(rows: list[dict], metric: str, names: list[str], roads: list[str], path: str, title: str,
                     reference: str = "passive", emphasis=(), flag: str = "", flag_label: str = "",
                     narrow: bool = False) -> str:
    """One panel per road of horizontal bars: each named run's `metric` as a % change from the reference run on
    that road (left of 0 is less). Names in `emphasis` are set in bold; runs with `flag` true are hatched.
    Side by side, as wide as the page's column; narrow: one above the other, NARROW_WIDTH_IN wide (a phone's)."""
    styles = line_styles(names)
    height = 0.75 + 0.3 * len(names)
    fig, axes = plt.subplots(len(roads) if narrow else 1, 1 if narrow else len(roads), sharey=True,
                             figsize=(NARROW_WIDTH_IN, 1.0 + height * len(roads)) if narrow else
                             (FIGURE_WIDTH_IN, 0.55 + height), layout="constrained", squeeze=False)
    for ax, road in zip(axes.flat, roads):
        changes = percent_changes(rows, metric, road, reference)
        flagged = {r["controller"] for r in rows if r["road"] == road and flag and r.get(flag)}
        for y, name in enumerate(names):  # a run missing on this road leaves its row empty
            if name not in changes:
                continue
            change = changes[name]
            ax.barh(y, change, color=styles[name][1], hatch="///" if name in flagged else None,
                    edgecolor="tab:red" if name in flagged else "none")
            ax.annotate(f"{change:+.0f} %".replace("-", "−"), (change, y), xytext=(3 if change >= 0 else -3, 0),
                        textcoords="offset points", ha="left" if change >= 0 else "right", va="center", fontsize=8)
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_yticks(range(len(names)), [styles[n][0] for n in names])
        for tick, name in zip(ax.get_yticklabels(), names):
            tick.set_fontweight("bold" if name in emphasis else "normal")
        ax.margins(x=0.32)
        ax.set(title=f"{road} road", xlabel=f"% change from {CONTROLLER_STYLE.get(reference, (reference,))[0]}")
        ax.grid(axis="x", alpha=0.3)
    axes[0, 0].invert_yaxis()
    if flag:
        fig.legend(handles=[Patch(facecolor="white", hatch="///", edgecolor="tab:red", label=flag_label)],
                   loc="outside lower center", fontsize=9, frameon=False)
    fig.suptitle(textwrap.fill(title, 42) if narrow else title)
    return _save(fig, os.path.dirname(path) or ".", os.path.basename(path))


def percent_changes(rows: list[dict], metric: str, road: str, reference: str = "passive") -> dict[str, float]:
    """{controller: 100 (metric / reference's metric - 1)} on one road; runs without the metric are left out."""
    on_road = {r["controller"]: r.get(metric) for r in rows if r["road"] == road}
    base = on_road.get(reference)
    if not base:
        return {}
    return {name: 100.0 * (value / base - 1.0) for name, value in on_road.items()
            if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)}


def _save(fig, directory: str, name: str) -> str:
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, name)
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)
    return path


def write_tables(rows: list[dict], columns: list[str], directory: str, stem: str = "summary") -> None:
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, f"{stem}.json"), "w", encoding="utf-8") as stream:
        json.dump(rows, stream, indent=2)
    with open(os.path.join(directory, f"{stem}.csv"), "w", encoding="utf-8", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows([{k: ("" if row.get(k) is None else row.get(k)) for k in columns} for row in rows])


# The body's content box is PAGE_COLUMN_PX wide (its max-width less 16 px padding a side): plots show 1:1.
PAGE_STYLE = """*{box-sizing:border-box}
body{font-family:system-ui,sans-serif;max-width:{body_width}px;margin:0 auto;padding:1em 16px 3em;line-height:1.45}
h1{font-size:1.7em;line-height:1.2}h2{margin-top:1.8em;border-bottom:1px solid #ddd}
section:first-of-type h2{border-bottom:3px solid #1f77b4}
img{display:block;max-width:100%;height:auto;margin:1em 0}
.table-scroll{overflow-x:auto;max-width:100%;margin:.5em 0 1.5em}
table{border-collapse:separate;border-spacing:0;border:solid #ddd;border-width:1px 0 0 1px;font-size:.85em;
font-variant-numeric:tabular-nums}
th,td{border:solid #ddd;border-width:0 1px 1px 0;padding:.25em .5em;text-align:right}td{white-space:nowrap}
th{background:#eef1f5;vertical-align:bottom;min-width:4.5em}
th:first-child,td:first-child{text-align:left;position:sticky;left:0;min-width:7em;box-shadow:inset -1px 0 0 #bbb}
td:first-child{background:#fff;white-space:normal}tr:nth-child(even) td{background:#f6f6f6}
code{background:#f2f2f2;padding:0 .2em}
@media (max-width:{phone}px){body{padding:.5em 10px 2em}h1{font-size:1.35em}}"""
PAGE_STYLE = PAGE_STYLE.replace("{body_width}", str(PAGE_COLUMN_PX + 2 * 16)).replace("{phone}", str(PHONE_MAX_PX))


def html_page(markdown_text: str, base_dir: str) -> str:
    """A Markdown report as one self-contained HTML page: each h2 and what follows it a <section>, each table in
    a box of its own that scrolls sideways, and its images (paths relative to base_dir) inlined as data URIs,
    so the one file opens anywhere, from a mail or another machine. An image NAME.png with a NAME.narrow.png
    beside it shows the narrow one on a screen up to PHONE_MAX_PX wide.

    Raises
    ------
    FileNotFoundError
        An image the report names is not in base_dir.
    """
    import markdown  # noqa: PLC0415 (only the study writes pages)

    body = markdown.markdown(markdown_text, extensions=["tables"], output_format="html")

    def inline(source: str) -> str:
        if source.startswith("data:"):
            return source
        with open(os.path.join(base_dir, html.unescape(source)), "rb") as stream:
            data = base64.b64encode(stream.read()).decode("ascii")
        kind = "svg+xml" if source.endswith(".svg") else os.path.splitext(source)[1].lstrip(".").lower()
        return f"data:image/{kind};base64,{data}"

    def picture(match) -> str:  # the narrow version of an image, if there is one, on a phone
        source = html.unescape(match.group(1))
        stem, extension = os.path.splitext(source)
        narrow = f"{stem}.narrow{extension}"
        if source.startswith("data:") or not os.path.isfile(os.path.join(base_dir, narrow)):
            return match.group(0)
        return (f'<picture><source media="(max-width: {PHONE_MAX_PX}px)" srcset="{inline(narrow)}">'
                f"{match.group(0)}</picture>")

    body = re.sub(r'<img\b[^>]*?\bsrc="([^"]+)"[^>]*>', picture, body)
    body = re.sub(r'(<img\b[^>]*?\bsrc=)"([^"]+)"', lambda m: f'{m.group(1)}"{inline(m.group(2))}"', body)
    body = re.sub(r"<table>.*?</table>", lambda m: f'<div class="table-scroll">{m.group(0)}</div>', body,
                  flags=re.S)
    title = next((line[2:].strip() for line in markdown_text.splitlines() if line.startswith("# ")), "report")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1"><title>{html.escape(title)}</title>'
            f"<style>{PAGE_STYLE}</style></head>\n<body>\n{_sections(body)}\n</body></html>\n")


def _sections(body: str) -> str:
    """Each h2 with what follows it, up to the next h2, as a <section> whose id is the heading's words."""
    head, *parts = re.split(r"(?=<h2>)", body)
    out = [head]
    for part in parts:
        heading = html.unescape(re.sub(r"<[^>]+>", "", re.match(r"<h2>(.*?)</h2>", part, re.S).group(1)))
        slug = re.sub(r"[^a-z0-9]+", "-", heading.lower()).strip("-")
        out.append(f'<section id="{slug}">\n{part.strip()}\n</section>\n')
    return "".join(out)
