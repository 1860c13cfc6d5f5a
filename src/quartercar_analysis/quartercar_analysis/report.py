"""The study report: tables (md, csv, json) and plots from recorded runs. No ROS imports."""
from __future__ import annotations

import base64
import csv
import html
import json
import os
import re

import matplotlib

matplotlib.use("Agg")  # files only; no display on CI
import matplotlib.pyplot as plt

from quartercar_analysis.recording_metrics import RunData

CONTROLLER_STYLE = {
    "passive": ("passive (0 N)", "tab:purple", "-"),
    "passive 1500 N": ("passive, 1500 N", "tab:brown", ":"),
    "p": ("P 2044", "tab:orange", "-"),
    "pi": ("PI 2044/29116", "tab:blue", "-"),
    "pid": ("PID 2044/29116/500", "tab:green", "-"),
    "skyhook": ("skyhook 4000 N s/m", "tab:red", "-"),
    "groundhook": ("groundhook 2000 N s/m", "tab:gray", "-"),
    "hybrid": ("hybrid 0.5 sky + 0.5 ground", "tab:olive", "-"),
    "lqr": ("LQR", "tab:cyan", "-"),
}


def _style(name: str):
    return CONTROLLER_STYLE.get(name, (name, None, "-"))


def plot_road(road: str, runs: dict[str, RunData], directory: str) -> list[str]:
    """Body displacement per controller on one chart, then actuator force and suspension travel."""
    paths = []
    fig, ax = plt.subplots(figsize=(9, 4.8))
    first = next(iter(runs.values())).trajectory
    ax.plot(first.time_s, first.road_m * 1e3, color="black", lw=1.0, ls="--", alpha=0.6, label="road x3")
    for name, run in runs.items():
        label, color, style = _style(name)
        t = run.trajectory
        ax.plot(t.time_s, t.body_displacement_m * 1e3, color=color, ls=style, label=label)
    ax.set(title=f"Body displacement x1 on the {road} road", xlabel="time [s]", ylabel="displacement [mm]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    paths.append(_save(fig, directory, f"body_{road}.png"))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6.4), sharex=True)
    for name, run in runs.items():
        label, color, style = _style(name)
        t = run.trajectory
        top.plot(t.time_s, t.force_n, color=color, ls=style, label=label)
        bottom.plot(t.time_s, (t.body_displacement_m - t.wheel_displacement_m) * 1e3, color=color, ls=style,
                    label=label)
    top.set(title=f"Actuator force and suspension travel on the {road} road", ylabel="force F [N]")
    bottom.set(xlabel="time [s]", ylabel="travel x1 − x2 [mm]")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    top.legend(loc="best", fontsize=9)
    paths.append(_save(fig, directory, f"force_travel_{road}.png"))
    return paths


def plot_parameter_study(groups: dict[str, dict[str, RunData]], directory: str, notes: dict[str, str]) -> str:
    """One panel per parameter set (old / each reading of §4.5), controllers overlaid."""
    # Own y scale per panel: a diverging run would flatten the stable ones.
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 4.6), squeeze=False)
    for ax, (title, runs) in zip(axes[0], groups.items()):
        for name, run in runs.items():
            label, color, style = _style(name)
            t = run.trajectory
            ax.plot(t.time_s, t.body_displacement_m * 1e3, color=color, ls=style, label=label)
        if title in notes:
            ax.text(0.02, 0.02, notes[title], transform=ax.transAxes, fontsize=8, va="bottom", color="tab:red")
        ax.set(title=title, xlabel="time [s]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("body displacement x1 [mm]")
    axes[0][0].legend(loc="upper right", fontsize=8)
    fig.suptitle("Report §4.5: ramp-step-ramp road, old vs new parameters")
    return _save(fig, directory, "parameter_change.png")


def _save(fig, directory: str, name: str) -> str:
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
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


PAGE_STYLE = """body{font-family:system-ui,sans-serif;max-width:75em;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;font-size:90%;margin:1em 0}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right}
th:first-child,td:first-child{text-align:left}tr:nth-child(even){background:#f6f6f6}img{max-width:100%}
code{background:#f2f2f2;padding:0 .2em}"""


def html_page(markdown_text: str, base_dir: str) -> str:
    """A Markdown report as one self-contained HTML page: its tables as HTML and its images (paths relative to
    base_dir) inlined as data URIs, so the one file opens anywhere, from a mail or another machine.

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

    body = re.sub(r'(<img\b[^>]*?\bsrc=)"([^"]+)"', lambda m: f'{m.group(1)}"{inline(m.group(2))}"', body)
    title = next((line[2:].strip() for line in markdown_text.splitlines() if line.startswith("# ")), "report")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{PAGE_STYLE}</style></head>\n<body>\n{body}\n</body></html>\n")
