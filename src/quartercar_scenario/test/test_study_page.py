"""The study's page (report/summary.html) built from small synthetic results: the headline first (the report's
question, our answer computed from the runs, one plot), then the plots, then the tables, each in a box of its own
that scrolls sideways; plots as wide as the page's column, colours a reader tells apart, legends off the data."""
import base64
import io
import itertools
import json
import re
from html.parser import HTMLParser
from types import SimpleNamespace

import matplotlib.colors
import matplotlib.image
import numpy as np
import pytest

from quartercar_analysis import report
from quartercar_analysis.offline import Trajectory
from quartercar_analysis.recording_metrics import RunData
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario import study
from road_profile.roads import make_road


def synthetic_run(label: str, index: int, profile: str) -> RunData:
    """A short made-up response, different for each index (the page's layout is tested, not the physics)."""
    t = np.arange(300) * 0.01
    road = np.where(t >= 0.5, 0.05, 0.0) if profile != "sine" else 0.05 * np.sin(2 * np.pi * t)
    body = road * (1.0 + (0.1 + 0.05 * index) * np.exp(-t) * np.sin(6.0 * t))
    wheel = 0.5 * (body + road)
    accel = np.gradient(np.gradient(body, t), t)
    force = 100.0 * index * np.sin(3.0 * t)
    zero = np.zeros_like(t)
    trajectory = Trajectory(t, body, wheel, zero, zero, accel, force, force, road)
    return RunData(label, trajectory, QuarterCarParameters(), make_road(profile), {"time_step": 0.01})


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The study's report from synthetic runs, and every figure the report code drew (left open to inspect)."""
    directory = tmp_path_factory.mktemp("report")
    done = [(item, SimpleNamespace(status="finished", message="", output=item.scenario.label),
             synthetic_run(item.scenario.label, index % 11, item.scenario.profile))
            for index, item in enumerate(study.study_runs(3.0))]
    figures = {}

    def keep(fig, directory, name):
        figures[name if "realism" not in directory else f"realism/{name}"] = fig
        path = save(fig, directory, name)
        return path

    save, close = report._save, report.plt.close
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(study, "report_comparison", lambda: [])  # the loop table has its own tests
        patch.setattr(report, "_save", keep)
        patch.setattr(report.plt, "close", lambda fig=None: None)
        study.write_report(done, str(directory))
    yield directory, figures
    for fig in figures.values():
        close(fig)


VOID = ("img", "meta", "br", "hr", "source")


class Page(HTMLParser):
    """The page's sections (id, images, tables) in order, and each table's enclosing element."""

    def __init__(self):
        super().__init__()
        self.sections, self.open, self.table_parents, self.style = [], [], [], ""
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "section":
            self.sections.append({"id": attrs.get("id"), "images": [], "tables": 0, "items": [], "sources": []})
        if tag == "source" and self.sections:
            self.sections[-1]["sources"].append(attrs)
        if tag == "li" and self.sections:
            self.sections[-1]["items"].append("")
        if tag == "img" and self.sections:
            self.sections[-1]["images"].append(attrs["src"])
        if tag == "table":
            self.table_parents.append(self.open[-1] if self.open else None)
            if self.sections:
                self.sections[-1]["tables"] += 1
        self._in_style = tag == "style"
        if tag not in VOID:
            self.open.append((tag, attrs.get("class")))

    def handle_endtag(self, tag):
        if tag not in VOID:
            self.open.pop()
        self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.style += data
        elif any(tag == "li" for tag, _ in self.open):
            self.sections[-1]["items"][-1] += data


def test_the_page_opens_with_the_headline_then_plots_then_tables_each_table_in_a_scrolling_box(written):
    directory, _ = written
    text = (directory / "summary.html").read_text()
    page = Page()
    page.feed(text)
    assert [s["id"] for s in page.sections] == ["the-report-s-question-and-our-answer", "plots", "tables"]
    headline, plots, tables = page.sections
    assert len(headline["images"]) == 1 and headline["tables"] == 0
    kind, data = headline["images"][0].split(",", 1)
    assert kind == "data:image/png;base64"
    assert base64.b64decode(data) == (directory / "headline.png").read_bytes()
    # On a phone, its narrow version: the roads' panels one above the other.
    [source] = headline["sources"]
    assert source["media"] == f"(max-width: {report.PHONE_MAX_PX}px)"
    narrow = base64.b64decode(source["srcset"].split(",", 1)[1])
    assert narrow == (directory / "headline.narrow.png").read_bytes()
    height, width = matplotlib.image.imread(io.BytesIO(narrow), format="png").shape[:2]
    assert width <= report.PHONE_MAX_PX and height > width
    # Per road body and force/travel, §4.5, realism's two, the Baja section's jump; its tables one per road.
    assert len(plots["images"]) == 3 * 2 + 1 + 2 + 1 and plots["tables"] == 0
    assert tables["tables"] == 3 * 2 + 3 + len(study.study_baja.ROADS) and not tables["images"]
    # Each table in a box of its own that scrolls sideways, so a wide table never runs off the page.
    assert page.table_parents == [("div", "table-scroll")] * len(page.table_parents)
    assert re.search(r"\.table-scroll\{[^}]*overflow-x:auto", page.style)
    assert '<meta name="viewport" content="width=device-width, initial-scale=1">' in text
    # The answer: the sentences computed from the study's own table (summary.json), one item each.
    answer = study.headline_answer(json.loads((directory / "summary.json").read_text()))
    assert len(answer) >= 3 and headline["items"] == answer


def test_every_plot_is_as_wide_as_the_page_column_and_the_section_45_figure_full_size(written):
    directory, _ = written
    page = Page()
    page.feed((directory / "summary.html").read_text())
    body = re.search(r"body\{[^}]*max-width:(\d+)px;[^}]*padding:[^ ]+ (\d+)px", page.style)
    assert body, "the page's column: a width in px less a padding in px"
    column = int(body.group(1)) - 2 * int(body.group(2))
    for section in page.sections:
        for source in section["images"]:
            png = io.BytesIO(base64.b64decode(source.split(",", 1)[1]))
            height, width = matplotlib.image.imread(png, format="png").shape[:2]
            assert width == column   # shown 1:1, its text at the size it was drawn
    height, width = matplotlib.image.imread(directory / "parameter_change.png").shape[:2]
    assert width == column and height / len(study.SECTION_45) >= 250   # a full-width panel per parameter set


def test_the_baja_section_has_its_table_plot_and_tables_and_no_other_table_gains_a_row(written):
    directory, _ = written
    baja = json.loads((directory / "baja.json").read_text())
    assert [(r["road"], r["controller"]) for r in baja] == [(road, c) for road in study.study_baja.ROADS
                                                            for c in study.CONTROLLERS]
    assert {r["group"] for r in json.loads((directory / "summary.json").read_text())} == {"study"}
    header = (directory / "baja.csv").read_text().splitlines()[0].split(",")
    assert header[:len(study.study_baja.TABLE)] == list(study.study_baja.TABLE)
    summary = (directory / "summary.md").read_text()
    assert "### A Baja course, off the ground (nonlinear corner)" in summary
    assert "![airborne_jump.png](airborne_jump.png)" in summary
    assert all(f"### The {road} road, nonlinear corner" in summary for road in study.study_baja.ROADS)


def distance(a, b) -> float:
    return float(np.linalg.norm(np.subtract(matplotlib.colors.to_rgb(a), matplotlib.colors.to_rgb(b))))


def test_the_runs_of_a_plot_have_colours_apart_and_no_legend_sits_on_the_data(written):
    _, figures = written
    for name, fig in figures.items():
        assert all(ax.get_legend() is None for ax in fig.axes), name   # legends outside the axes, or none
        if name.startswith(("body_", "force_travel_", "realism/", "airborne_")):
            # Small multiples: each panel's own run is its last line, the panel titled with its name.
            panels = {ax.get_title(): ax.get_lines()[-1].get_color() for ax in fig.axes if ax.get_visible()}
            assert len(panels) >= 5, name
            colours = list(panels.values())
        elif name.startswith("headline"):
            colours = [bar.get_facecolor() for bar in fig.axes[0].patches]
        else:
            colours = [line.get_color() for ax in fig.axes for line in ax.get_lines()
                       if not line.get_label().startswith("_")]
        assert len(colours) >= 3, name
        for a, b in itertools.combinations(colours, 2):
            assert distance(a, b) >= 0.25, (name, a, b)
    assert {"headline.png", "body_step.png", "force_travel_sine.png", "parameter_change.png",
            "realism/body_step.png", "airborne_jump.png"} <= set(figures)


def rows_of(values: dict, extra=None) -> list[dict]:
    """Study rows: {controller: Wk rms on each road} and any more metrics per (road, controller)."""
    extra = extra or {}
    return [{"road": road, "controller": name, "weighted_rms_body_accel_mps2": by_road[i],
             **extra.get((road, name), {})} for name, by_road in values.items() for i, road in enumerate(study.ROADS)]


COMFORT = {"passive": (1.0, 2.0, 0.5), "p": (0.9, 1.9, 0.505), "pi": (1.2, 2.2, 0.55), "pid": (1.05, 2.1, 0.51),
           "report_pid": (1.1, 2.05, 0.55), "skyhook": (0.5, 0.6, 0.45), "lqr": (0.3, 0.4, 0.15)}
STEP = {("step", "passive"): {"overshoot_pct": 55.0, "rms_force_n": 0.0},
        ("step", "pid"): {"overshoot_pct": 16.4, "rms_force_n": 837.2},
        ("step", "skyhook"): {"overshoot_pct": -4e-12, "rms_force_n": 97.6},
        ("step", "lqr"): {"overshoot_pct": 8.0, "rms_force_n": 167.0, "wheel_lift_off": True,
                          "peak_tire_unloading_n": 4907.4}}


def test_the_answer_is_read_off_the_runs():
    overshoot, family, smoothest, grounded = study.headline_answer(rows_of(COMFORT, STEP))
    assert overshoot == ("On the step road the PID cuts the body's overshoot from 55.0 % (passive) to 16.4 %, "
                         "with 837 N rms of actuator force.")
    # P on the ramp-step-ramp road is 10 % below passive, PI there 20 % above: the extremes of the four.
    assert family.startswith("But the report's controllers do not ride better:")
    assert "by −10 % (P on the ramp-step-ramp road) to +20 % (PI on the ramp-step-ramp road)" in family
    assert family.endswith("smoother on some roads and rougher on others.")
    static = (300.0 + 50.0) * 9.80665
    assert smoothest == ("The smoothest ride on all three roads is the LQR's (−70 %, −80 % and −70 % on the "
                         "ramp-step-ramp, sine and step roads); but on the step road the LQR's wheel leaves the "
                         f"road (its tyre unloads by 4907 N, more than the {static:.0f} N static load).")
    assert grounded == ("Of the controllers whose wheel stays on the road, skyhook rides smoothest: −50 %, −70 % and "
                        "−10 % on the three roads, with 0.0 % overshoot and 98 N rms of force on the step road.")


def test_the_answer_follows_the_numbers_when_they_change():
    better = {**COMFORT, "p": (0.9, 1.9, 0.45), "pi": (0.95, 1.95, 0.49), "pid": (0.8, 1.8, 0.45),
              "report_pid": (0.99, 1.99, 0.48)}
    grounded = {key: {k: v for k, v in metrics.items() if k != "wheel_lift_off"} for key, metrics in STEP.items()}
    _, family, smoothest = study.headline_answer(rows_of(better, grounded))
    assert family.startswith("And the report's controllers ride better:") and "smoother on every road" in family
    assert "wheel" not in smoothest   # no lift-off: no caveat, and no second-best sentence
    worse = {**COMFORT, "p": (1.01, 2.1, 0.6)}
    assert "rougher on every road" in study.headline_answer(rows_of(worse, STEP))[1]
    assert study.headline_answer(rows_of({"passive": (1.0, 1.0, 1.0)})) == []   # nothing to compare: no claims
