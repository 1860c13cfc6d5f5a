"""A road and a metric from another distribution, registered only by their entry points (one module and its
dist-info on PYTHONPATH, nothing of the project edited), work like the built-in ones: the road drives a run
offline and through the nodes with the heights its function gives, the metric is in every run's metrics."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from quartercar_common import contract
from quartercar_recording.reader import read_recording

MODULE = "washboard_plugin"
SOURCE = '''
"""A washboard road and a metric of the road's and body's extremes (a distribution of a user's own)."""
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class WashboardParameters:
    ripple_height: float = field(default=0.004, metadata={"unit": "m", "description": "crest to trough",
                                                          "range": (0.0, 0.1)})
    ripple_period: float = field(default=0.08, metadata={"unit": "s", "description": "one ripple at speed",
                                                         "range": (1e-3, None)})
    start_time: float = field(default=0.1, metadata={"unit": "s", "description": "when the ripples start"})


class Washboard:
    """Corrugated gravel: sine-squared ripples from start_time on."""

    Parameters = WashboardParameters

    def __init__(self, parameters):
        self.parameters = parameters

    def height(self, t):
        p = self.parameters
        since = np.asarray(t, dtype=float) - p.start_time
        return np.where(since >= 0.0, p.ripple_height * np.sin(np.pi * since / p.ripple_period) ** 2, 0.0)


def extremes(run):
    return {"road_peak_to_peak_m": float(np.ptp(run.road)), "body_peak_m": float(np.max(np.abs(run.body))),
            "plant_sprung_mass_kg": float(run.parameters["plant"]["sprung_mass"])}
'''
ENTRY_POINTS = f"""[quartercar.roads]
washboard = {MODULE}:Washboard

[quartercar.metrics]
extremes = {MODULE}:extremes
"""
SETS = ("--set", "ripple_height=0.006", "--set", "ripple_period=0.05")


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    """The distribution: its module and a dist-info with the entry points, in a directory on PYTHONPATH."""
    site = tmp_path_factory.mktemp("site")
    (site / f"{MODULE}.py").write_text(SOURCE)
    info = site / "washboard_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: washboard-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    sys.path.insert(0, str(site))  # this process computes the reference heights with the plugin's own function
    try:
        import washboard_plugin
        yield washboard_plugin, {**os.environ, "PYTHONPATH": os.pathsep.join([str(site),
                                                                             os.environ.get("PYTHONPATH", "")])}
    finally:
        sys.path.remove(str(site))


def quartercar(environ, *args, timeout=240):
    done = subprocess.run(["quartercar", *args], env=environ, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr
    return done.stdout


def expected_heights(module, stamps):
    road = module.Washboard(module.WashboardParameters(ripple_height=0.006, ripple_period=0.05))
    return road.height(stamps)


def check_recording(module, path, extra):
    """The road samples are the function's heights at their stamps; the metric is in `quartercar metrics`."""
    rec = read_recording(path, topics=(contract.ROAD_SAMPLE, contract.PLANT_ROAD))
    topic = contract.ROAD_SAMPLE if contract.ROAD_SAMPLE in rec.topics else contract.PLANT_ROAD
    samples = rec.topics[topic]
    heights = samples["position"][:, 0]
    np.testing.assert_allclose(heights, expected_heights(module, samples["stamp_s"]), rtol=0, atol=1e-15)
    assert np.ptp(heights) > 0.005  # the ripples reached the plant: the heights compared are real motion
    metrics = json.loads(quartercar(extra, "metrics", path, "--json"))
    plant = rec.topics[contract.PLANT_ROAD]
    assert metrics["road_peak_to_peak_m"] == pytest.approx(float(np.ptp(plant["position"][:, 0])), rel=1e-12)
    assert metrics["plant_sprung_mass_kg"] == 300.0 and metrics["body_peak_m"] > 0.0
    assert metrics["rms_body_accel_mps2"] > 0 and metrics["steps"] > 0  # the built-in metrics are still there
    return metrics


def test_the_road_is_listed_with_its_parameters(plugin):
    _, environ = plugin
    listed = {r["name"]: r for r in json.loads(quartercar(environ, "roads", "--json"))}
    assert {"step", "sine", "ramp-step-ramp", "bump", "chirp", "multisine", "iso8608", "file"} < set(listed)
    washboard = listed["washboard"]
    assert (washboard["class"], washboard["distribution"]) == (f"{MODULE}:Washboard", "washboard-plugin")
    assert washboard["description"] == "Corrugated gravel: sine-squared ripples from start_time on."
    assert washboard["parameters"][0] == {"name": "ripple_height", "type": "float", "default": 0.004, "unit": "m",
                                          "range": "[0, 0.1]", "minimum": 0.0, "maximum": 0.1,
                                          "description": "crest to trough", "read_only": False}
    assert [p["name"] for p in washboard["parameters"]] == ["ripple_height", "ripple_period", "start_time"]


def test_the_road_drives_an_offline_run_and_the_metric_is_in_its_metrics(plugin, tmp_path):
    module, environ = plugin
    path = str(tmp_path / "offline.mcap")
    printed = json.loads(quartercar(environ, "simulate", "--profile", "washboard", *SETS, "--duration", "0.5",
                                    "--engine", "offline", "--json", "--output", path))
    metrics = check_recording(module, path, environ)
    assert printed["road_peak_to_peak_m"] == metrics["road_peak_to_peak_m"]


def test_the_road_drives_the_nodes_in_lockstep(plugin, tmp_path):
    module, environ = plugin
    path = str(tmp_path / "nodes.mcap")
    # inprocess: the loop's nodes over DDS in the command's process, the road node loaded from the entry point
    quartercar(environ, "simulate", "--profile", "washboard", *SETS, "--duration", "0.3", "--engine", "inprocess",
               "--output", path)
    check_recording(module, path, environ)  # /road/sample: what the road node sent, stamp by stamp


def test_the_python_api_has_the_metric_in_simulate_and_load(plugin, tmp_path):
    _, environ = plugin
    script = textwrap.dedent(f"""
        import json, quartercar
        run = quartercar.simulate(profile="washboard", set={{"ripple_height": 0.006, "ripple_period": 0.05}},
                                  duration=0.5, output={str(tmp_path / "api.mcap")!r})
        again = quartercar.load(run.recording)
        print(json.dumps([run.metrics["road_peak_to_peak_m"], again.metrics["road_peak_to_peak_m"],
                          float(again.road.max() - again.road.min()), again.parameters["road"]["profile"]]))
    """)
    done = subprocess.run([sys.executable, "-c", script], env=environ, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    simulated, loaded, span, profile = json.loads(done.stdout)
    assert simulated == loaded == pytest.approx(span, rel=1e-12) and span > 0.005 and profile == "washboard"


def test_a_study_file_takes_the_road_and_the_study_and_sweep_tables_the_metric(plugin, tmp_path):
    _, environ = plugin
    study = tmp_path / "washboard.yaml"
    study.write_text("profile: [step, washboard]\ncontrollers: [passive]\nduration: 0.5\n"
                     "grid:\n  ripple_period: [0.05, 0.1]\nplot:\n  metrics: [road_peak_to_peak_m]\n")
    script = textwrap.dedent(f"""
        import json
        from quartercar_scenario.study import RUN_TABLE, with_added_metrics
        from quartercar_scenario.study_file import load_study
        from quartercar_scenario.sweep import table_columns
        study = load_study({str(study)!r})
        print(json.dumps([[r.profile for r in study.runs()], table_columns(study),
                          list(with_added_metrics(RUN_TABLE))[len(RUN_TABLE):]]))
    """)
    done = subprocess.run([sys.executable, "-c", script], env=environ, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    profiles, sweep_columns, study_columns = json.loads(done.stdout)
    assert profiles == ["step", "washboard"] * 2
    assert {"road_peak_to_peak_m", "body_peak_m", "plant_sprung_mass_kg"} <= set(sweep_columns)
    assert study_columns == ["road_peak_to_peak_m", "body_peak_m", "plant_sprung_mass_kg"]


def test_a_bad_value_names_the_parameter_before_any_node_starts(plugin):
    _, environ = plugin
    done = subprocess.run(["quartercar", "simulate", "--profile", "washboard", "--set", "ripple_height=0.5"],
                          env=environ, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "ripple_height must be in [0, 0.1], got 0.5" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
