"""quartercar tune says what each figure is a figure of: the linear loop's reference step, and the step road run
that `quartercar simulate --params FILE` makes with the gains it wrote."""
import json

import pytest
import yaml

import quartercar
from quartercar_cli.main import main


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    path = tmp_path_factory.mktemp("tune") / "tuned.yaml"
    assert main(["tune", "--crossover", "10", "--output", str(path), "--json"]) == 0
    return path


def test_the_loop_figures_and_the_road_run_are_told_apart(tuned, capsys):
    assert main(["tune", "--crossover", "10", "--output", str(tuned), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert "unit step of the reference" in printed["loop"] and "X1/F of the physical plant" in printed["loop"]
    loop, road = printed["characteristics"], printed["road_run"]["metrics"]
    # the figures: the loop's 2.92 % and 0.164 s; the road run's -44.03 % and no rise
    assert loop["overshoot_pct"] == pytest.approx(2.92, abs=0.01)
    assert loop["rise_time_s"] == pytest.approx(0.164, abs=0.001)
    assert road["overshoot_pct"] == pytest.approx(-44.03, abs=0.01) and road["rise_time_s"] is None
    assert "step road" in printed["road_run"]["description"]
    # the same run through the Python API's own path (recorded, then measured from the file)
    gains = yaml.safe_load(tuned.read_text())["/**"]["ros__parameters"]
    run = quartercar.simulate(profile="step", controller="pid", engine="offline", set=gains)
    for key in ("settling_time_s", "overshoot_pct", "steady_state_error_m", "peak_body_displacement_m",
                "peak_force_n"):
        assert road[key] == pytest.approx(run.metrics[key], rel=1e-9, abs=1e-12), key


def test_the_text_output_labels_both(tuned, capsys):
    capsys.readouterr()
    assert main(["tune", "--crossover", "10", "--output", str(tuned)]) == 0
    out = capsys.readouterr().out
    assert out.count("loop: the linear loop T = CG/(1+CG)") == 1
    road = out[out.index("road run: the step road"):]
    assert "overshoot_pct                -44.02" in road and "rise_time_s                  -" in road
    assert f"quartercar simulate --controller pid --params {tuned}" in out


def test_the_params_file_keeps_the_pid_options_the_loop_had(tmp_path, capsys):
    path = tmp_path / "limited.yaml"
    assert main(["tune", "--crossover", "10", "--set", "output_limit=5000", "--output", str(path)]) == 0
    assert yaml.safe_load(path.read_text())["/**"]["ros__parameters"]["output_limit"] == 5000.0
