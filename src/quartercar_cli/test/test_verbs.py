"""Verbs end to end from plain calls: tune's params file reaches the PID node through simulate and loop, and a
sweep task's arguments read back through simulate's parser as exactly the scenario it was given."""
import argparse
import datetime as real_datetime
import json
import os
from dataclasses import replace

import pytest
import rclpy
import yaml
from ament_index_python.packages import get_package_share_directory

from quartercar_cli.main import main
from quartercar_cli.verb import simulate
from quartercar_common.params_file import check_params_file
from quartercar_scenario import scenario as scenario_module
from quartercar_scenario.scenario import Scenario
from quartercar_scenario.study_file import load_study
from quartercar_scenario.sweep_task import simulate_arguments

STUDIES = os.path.join(get_package_share_directory("quartercar_scenario"), "studies")


def test_cli_errors_are_one_line(capsys):
    assert main(["tune", "--crossover", "50"]) == 2
    assert main(["tune", "--crossover", "10", "--weights", "1,2"]) == 2
    assert main(["tune", "--crossover", "10", "--set", "ks=1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("quartercar: error: ") for line in err)
    assert "unknown parameter(s) ks" in err[2]


def _effective_gains(args):
    context = rclpy.context.Context()
    rclpy.init(args=args, context=context)
    try:
        node = rclpy.create_node("pid_controller", context=context)
        values = {name: node.declare_parameter(name, 0.0).value for name in ("kp", "ki", "kd", "derivative_filter")}
        node.destroy_node()
        return values
    finally:
        rclpy.shutdown(context=context)


def test_params_file_reaches_the_pid_node_through_simulate_and_loop(tmp_path, capsys):
    path = tmp_path / "tuned.yaml"
    assert main(["tune", "--crossover", "10", "--phase-margin", "60", "--set", "derivative_filter=200",
                 "--output", str(path), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    check_params_file(str(path))  # the nodes' own params-file check
    gains = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    assert gains == {k: printed[k] for k in ("kp", "ki", "kd", "derivative_filter")}
    assert gains["derivative_filter"] == 200.0
    # what quartercar simulate --params gives the node: the tuned gains win over the preset's
    spec = Scenario(controller="pid", params_files=[str(path)]).controller_spec("pid", {})
    assert _effective_gains(spec.ros_args()) == gains
    # and --set still wins over the file
    spec = Scenario(controller="pid", params_files=[str(path)], sets={"kp": 1000.0}).controller_spec("pid", {})
    assert _effective_gains(spec.ros_args())["kp"] == 1000.0
    # quartercar loop reads the file back to the same loop
    assert main(["loop", "--params", str(path), "--json"]) == 0
    loop = json.loads(capsys.readouterr().out)
    assert loop["gain_crossover_rad_s"] == pytest.approx(10.0, rel=0.01)
    assert loop["phase_margin_deg"] == pytest.approx(60.0, abs=0.01)


def test_simulate_reads_back_exactly_the_scenario_a_task_is_given():
    study_run = load_study(os.path.join(STUDIES, "stiffness.yaml")).runs()[3]
    assert (study_run.values, study_run.controller) == ({"suspension_stiffness": 9000.0}, "pid")
    scenario = replace(study_run.scenario, profile="sine", controller="pi", duration=1.5, time_step=5e-4,
                       sets={"suspension_stiffness": 9000, "amplitude": 0.01, "bumpless": False,
                             "anti_windup": "back_calculation"})
    parser = argparse.ArgumentParser()
    simulate.add_arguments(parser)
    arguments = simulate_arguments(scenario, "/tmp/x.mcap")
    assert arguments[0] == "simulate"
    back = simulate.scenario_from(parser.parse_args(arguments[1:]))
    assert back.sets == scenario.sets and all(type(back.sets[k]) is type(v) for k, v in scenario.sets.items())
    assert (back.profile, back.controller, back.duration, back.time_step) == ("sine", "pi", 1.5, 5e-4)


@pytest.mark.parametrize("late,warns", [(3, False), (4, True)])
def test_a_realtime_run_prints_its_timing_and_warns_over_a_tenth_of_a_percent(capsys, late, warns):
    simulate.print_timing({"steps": 3000, "late_steps": late, "late_steps_pct": 100.0 * late / 3000,
                           "jitter_p99_us": 659.0})
    err = capsys.readouterr().err.splitlines()
    assert err[0] == f"realtime: {late} of 3000 steps late ({100.0 * late / 3000:.2f} %), step-start jitter p99 659 us"
    assert (len(err) == 2 and err[1].startswith("quartercar: warning: more than 0.1 % of the steps")) == warns


def test_default_outputs_of_one_second_are_reserved_and_never_shared(tmp_path, monkeypatch):
    class OneSecond:  # every call in the same second
        class datetime:
            @staticmethod
            def now():
                return real_datetime.datetime(2026, 12, 23, 20, 0, 0)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(scenario_module, "datetime", OneSecond)
    scenario = Scenario(profile="step", controller="pid")
    paths = [simulate.default_output(scenario) for _ in range(3)]
    assert paths == [os.path.join("runs", f"20261223-200000-{scenario.label}{suffix}.mcap")
                     for suffix in ("", "-2", "-3")]
    assert all(os.path.isfile(p) for p in paths)


def test_an_existing_output_is_refused_unless_overwrite(tmp_path, capsys):
    taken = tmp_path / "taken.mcap"
    taken.write_bytes(b"another run's file")
    assert main(["simulate", "--engine", "offline", "--duration", "0.1", "--output", str(taken)]) == 2
    assert capsys.readouterr().err.strip() == (f"quartercar: error: --output {taken} exists; choose another file or "
                                               "pass --overwrite")
    assert taken.read_bytes() == b"another run's file"
    assert main(["simulate", "--engine", "offline", "--duration", "0.1", "--output", str(taken), "--overwrite",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["steps"] == 100


def test_urdf_prints_or_writes_the_plants_description(tmp_path, capsys):
    from quartercar_plant.description import vehicle_urdf
    from quartercar_plant.vehicles import VehicleParameters

    assert main(["urdf", "--set", "model=full", "--set", "body_mass=250.0"]) == 0
    assert capsys.readouterr().out == vehicle_urdf("full", VehicleParameters(body_mass=250.0))
    path = tmp_path / "rsp.yaml"
    assert main(["urdf", "--params-file", str(path)]) == 0
    assert capsys.readouterr().out.startswith(f"{path}: robot_description (")
    written = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]["robot_description"]
    assert '<robot name="quarter_car">' in written
    assert main(["urdf", "--set", "kp=1.0"]) == 2
    assert capsys.readouterr().err.strip() == "quartercar: error: --set kp: not a plant parameter"
