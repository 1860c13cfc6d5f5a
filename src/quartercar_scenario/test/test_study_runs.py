"""The study's run list and realism table, without running anything (the study itself is `make demo`)."""
import dataclasses

from quartercar_scenario.scenario import controller_names, node_parameters
from quartercar_scenario.study import CONTROLLERS, REALISM, ROADS, realism_rows, study_runs


def test_every_road_meets_every_controller_and_each_realism_option():
    runs = study_runs(10.0)
    study = {(r.road, r.controller) for r in runs if r.group == "study"}
    assert {(road, c) for road in ROADS for c in CONTROLLERS} <= study
    assert set(CONTROLLERS) == set(controller_names())
    realism = [r for r in runs if r.group == "realism"]
    assert [r.controller for r in realism] == list(REALISM)
    assert all(r.scenario.controller == "lqr" and r.scenario.profile == "step" for r in realism)
    assert realism[-1].scenario.sets == {k: v for sets in list(REALISM.values())[:3] for k, v in sets.items()}
    labels = [r.scenario.label for r in runs]
    assert len(labels) == len(set(labels))   # one recording each
    assert len(runs) == 3 * 11 + 1 + 6 + 4 + 6 * 11   # the Baja section: the step and five roads


def test_realism_options_reach_the_nodes_that_declare_them():
    for sets in REALISM.values():
        for name in sets:
            assert any(name in node_parameters()[node] for node in ("plant", "lqr_controller")), name
    assert "control_period" in node_parameters()["lqr_controller"]
    assert "actuator_time_constant" in node_parameters()["plant"] and "sensor_seed" in node_parameters()["plant"]


def test_realism_table_starts_with_the_ideal_study_run():
    rows = [{"group": "study", "road": "step", "controller": "lqr", "rms_body_accel_mps2": 0.2},
            {"group": "study", "road": "sine", "controller": "lqr"},
            {"group": "realism", "road": "step", "controller": "control at 200 Hz", "rms_body_accel_mps2": 0.3}]
    table = realism_rows(rows)
    assert [r["setting"] for r in table] == ["ideal (study run)", "control at 200 Hz"]
    assert table[0]["rms_body_accel_mps2"] == 0.2


# The runs test_report_is_written_from_the_runs builds the report from: every group's runs, but of the study's and
# the Baja section's controllers only these (each panel and run costs plotting time; the report's shape is the same):
# passive, the plots' and the headline's reference; pid, the §4.5 plot's old-parameters panel; skyhook and lqr.
REPORT_CONTROLLERS = ("passive", "pid", "skyhook", "lqr")


def offline_done(duration, controllers=None):
    """The study's runs through the offline loop, shaped like execute()'s output; of the study's and the Baja
    section's runs only those of `controllers` if given."""
    from types import SimpleNamespace

    from quartercar_analysis.recording_metrics import RunData
    from quartercar_plant.model import QuarterCarParameters
    from quartercar_scenario import study_baja
    from quartercar_scenario.offline import run_scenario_offline
    from road_profile.roads import make_road

    done = []
    for item in study_runs(duration):
        if controllers is not None and item.group in ("study", study_baja.GROUP) and item.controller not in controllers:
            continue
        s = dataclasses.replace(item.scenario, duration=duration)  # also the 20 s section 4.5 runs: the report's
        # shape is what is tested here
        params = QuarterCarParameters(**{k: v for k, v in s.sets.items() if k in QuarterCarParameters.names()})
        data = RunData(s.label, run_scenario_offline(s), params, make_road(s.profile),
                       {"time_step": s.time_step})
        done.append((item, SimpleNamespace(status="finished", message="", output=s.label), data))
    return done


def test_report_is_written_from_the_runs(tmp_path, monkeypatch):
    from quartercar_analysis import report
    from quartercar_scenario import study

    monkeypatch.setattr(study, "report_comparison", lambda: [])  # the loop table has its own tests
    monkeypatch.setattr(report, "FIGURE_DPI", 30)  # the plots' sizes have their own tests (test_study_page.py)
    text = study.write_report(offline_done(1.0, REPORT_CONTROLLERS), str(tmp_path))
    assert "skyhook" in text and "lqr" in text
    summary = (tmp_path / "summary.md").read_text()
    assert "## Hardware realism (LQR on the step road)" in summary
    for setting in ("ideal (study run)", *REALISM):
        assert setting in summary
    assert (tmp_path / "realism" / "body_step.png").is_file()
    import json
    realism = json.loads((tmp_path / "realism.json").read_text())
    assert [r["setting"] for r in realism] == ["ideal (study run)", *REALISM]
    ideal, lag = realism[0], realism[1]
    assert ideal["rms_force_n"] != lag["rms_force_n"]     # the option changed the run
    change = json.loads((tmp_path / "parameter_change.json").read_text())
    assert {r["group"] for r in change} == set(list(study.SECTION_45)[1:])
    # The one page: the Markdown's tables as HTML tables, and every plot inside it, byte for byte.
    import base64
    from html.parser import HTMLParser

    class Page(HTMLParser):
        tables, images = 0, []

        def handle_starttag(self, tag, attrs):
            self.tables += tag == "table"
            if tag == "img":
                self.images.append(dict(attrs))

    page = Page()
    page.feed((tmp_path / "summary.html").read_text())
    assert page.tables == summary.count("\n|---") and page.tables >= 4
    plots = [line[line.index("(") + 1:-1] for line in summary.splitlines() if line.startswith("![")]
    assert len(page.images) == len(plots) and "realism/body_step.png" in plots
    for image, plot in zip(page.images, plots):
        kind, data = image["src"].split(",", 1)
        assert kind == "data:image/png;base64"
        assert base64.b64decode(data) == (tmp_path / plot).read_bytes()


def test_offline_scenarios_build_the_nodes_controllers():
    import pytest

    from quartercar_controller.interface import State
    from quartercar_scenario.offline import controller_for, run_scenario_offline
    from quartercar_scenario.scenario import Scenario, ScenarioError

    pi = controller_for("pi", {}).controller
    assert (pi.settings.kp, pi.settings.ki, pi.settings.kd) == (2044.0, 29116.0, 0.0)   # the report's PI
    lqr = controller_for("lqr", {"control_period": 0.005, "sprung_mass": 250.0, "force_weight": 1e-5}).controller
    assert lqr.core.time_step == 0.005 and lqr.core.params.sprung_mass == 250.0
    assert lqr.core.settings.force_weight == 1e-5
    assert controller_for("hybrid", {"blend": 0.2}).controller.settings.blend == 0.2
    assert controller_for("passive", {"constant_force": 1500.0}).command(State(0.0, 0.1, 0.0)) == 1500.0
    with pytest.raises(ScenarioError, match="^swaps: the offline engine runs one controller"):
        run_scenario_offline(Scenario(controller="pid", duration=1.0, swaps=[(0.5, "pi")]))
