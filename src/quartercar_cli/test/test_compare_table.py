"""quartercar compare's table: one value a cell, so it is as wide as its numbers; recorded_fraction is summarised
by its minimum and the topic it belongs to."""
import json

import pytest

from quartercar_analysis.compare import metric_differences
from quartercar_analysis.recording_metrics import load_run
from quartercar_cli.main import main
from quartercar_scenario.offline_recording import record_scenario_offline
from quartercar_scenario.scenario import Scenario


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    paths = [str(folder / f"{controller}.mcap") for controller in ("passive", "pid")]
    for path, controller in zip(paths, ("passive", "pid")):
        record_scenario_offline(Scenario(profile="step", controller=controller, duration=1.0), path)
    return paths


def test_the_table_is_as_wide_as_its_numbers(recordings, tmp_path, capsys):
    assert main(["compare", *recordings, "--plot", str(tmp_path / "cmp.png")]) == 0
    lines = capsys.readouterr().out.splitlines()
    table = lines[:lines.index("")]
    # the widest cells are a comfort reaction ("uncomfortable / very uncomfortable") and the B - A header
    assert max(len(line) for line in table) <= 130, max(table, key=len)
    rows = {line.split()[0]: line.split()[1:] for line in table[2:]}
    assert rows["recorded_fraction_min"] == ["1", "1", "0"]
    assert rows["recorded_fraction_min_topic"] == ["/plant/joint_states", "/plant/joint_states", "-"]


def test_every_cell_is_one_value_and_the_minimum_names_its_topic(recordings):
    runs = [load_run(path) for path in recordings]
    runs[1].message_counts["/plant/imu"] = 750  # of 1000 steps: the recorder lost a quarter of the IMU
    _, table = metric_differences(runs, table_cells=True)
    assert all(cell is None or isinstance(cell, (bool, int, float, str)) for row in table.values() for cell in row)
    assert table["recorded_fraction_min"] == [1.0, 0.75, -0.25]
    assert table["recorded_fraction_min_topic"] == ["/plant/joint_states", "/plant/imu", None]
    # the JSON keeps every topic's fraction
    _, full = metric_differences(runs)
    assert full["recorded_fraction"][1]["/plant/imu"] == 0.75 and len(full["recorded_fraction"][1]) == 3


def test_the_json_keeps_the_fractions_per_topic(recordings, tmp_path, capsys):
    assert main(["compare", *recordings, "--plot", str(tmp_path / "cmp.png"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["metrics"]["recorded_fraction"][0]["/plant/joint_states"] == 1.0
