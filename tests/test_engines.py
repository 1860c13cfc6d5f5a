"""One engine interface: the CLI and the Python API go through one dispatch, every engine gives back the same
RunResult with the same metrics, options are checked before anything starts, and a Scenario is an immutable
library object whose errors name its settings (the CLI's flags are the verb's)."""
import dataclasses
import os
import pickle

import pytest

import quartercar
from quartercar_scenario import engines
from quartercar_scenario.engines import RunOptions
from quartercar_scenario.run_result import RunResult
from quartercar_scenario.scenario import Scenario, ScenarioError

UNTIMED = {"wall_time_s", "steps_per_s", "answer_wait_p50_us", "answer_wait_p99_us", "recorded_fraction",
           "recording", "controller_compute_p50_us", "controller_compute_p99_us"}


class Spy:
    """An engine that records the calls it gets and hands them to the real one."""

    def __init__(self, engine):
        self.engine, self.name, self.calls = engine, engine.name, []

    def check(self, scenario, options):
        self.calls.append(("check", scenario))
        return self.engine.check(scenario, options)

    def run(self, scenario, output, options):
        self.calls.append(("run", scenario))
        return self.engine.run(scenario, output, options)


def test_the_cli_and_the_api_run_through_the_one_dispatch(monkeypatch, tmp_path, capsys):
    from quartercar_cli.main import main

    spy = Spy(engines.ENGINES["offline"])
    monkeypatch.setitem(engines.ENGINES, "offline", spy)
    assert main(["simulate", "--engine", "offline", "--duration", "0.3", "--json",
                 "--output", str(tmp_path / "cli.mcap")]) == 0
    cli_calls, spy.calls = spy.calls, []
    run = quartercar.simulate(duration=0.3, engine="offline", output=str(tmp_path / "api.mcap"))  # recorded, as the CLI
    assert [call for call, _ in cli_calls] == [call for call, _ in spy.calls] == ["check", "run"]
    assert cli_calls[0][1] == spy.calls[0][1] == Scenario(duration=0.3)  # the same scenario from both front ends
    assert run.metrics["steps"] == 300


def test_every_engine_gives_the_same_result_type_and_metrics(tmp_path):
    from quartercar_analysis.recording_metrics import recording_metrics

    scenario = Scenario(profile="step", controller="pid", duration=0.5, sets={"start_time": 0.1})
    results = {name: engines.run(scenario, name, str(tmp_path / f"{name}.mcap")) for name in engines.ENGINES}
    assert set(results) == {"offline", "batched", "inprocess", "composed", "processes"}
    for name, result in results.items():
        assert type(result) is RunResult, name
        assert result.status == "finished" and result.plant_summary["steps"] == 500, name
    offline = recording_metrics(results["offline"].output)
    assert offline["steps"] == 500 and offline["peak_body_displacement_m"] > 0.01  # the step moved the body
    for name in ("inprocess", "composed", "processes"):
        metrics = recording_metrics(results[name].output)
        assert set(metrics) == set(offline), name
        differ = {k: (offline[k], metrics[k]) for k in offline
                  if k not in UNTIMED and metrics[k] != pytest.approx(offline[k], abs=1e-9)}
        assert not differ, name


@pytest.fixture
def nothing_starts(monkeypatch):
    """Every way an engine starts its run fails the test."""
    from quartercar_scenario import inprocess, offline_recording, processes, runner

    def started(*_args, **_kwargs):
        raise AssertionError("the run started")
    monkeypatch.setattr(processes.subprocess, "Popen", started)
    monkeypatch.setattr(runner.Runner, "__init__", started)
    monkeypatch.setattr(inprocess.InProcessRunner, "__init__", started)
    monkeypatch.setattr(offline_recording, "record_scenario_offline", started)


@pytest.mark.parametrize("engine,settings,options,message", [
    ("offline", {}, {"rt_priority": 5}, "rt_priority: the offline engine"),
    ("offline", {}, {"pin_cpus": True}, "pin_cpus: the offline engine"),
    ("offline", {"mode": "realtime"}, {}, "mode: the offline engine runs lockstep"),
    ("offline", {"swaps": [(0.1, "pi")]}, {}, "swaps: the offline engine"),
    ("offline", {"sets": {"model": "half"}}, {}, "model: the offline engine runs the quarter car"),
    ("inprocess", {"kill_controller_at": 0.1}, {}, "kill_controller_at needs the nodes in separate processes"),
    ("inprocess", {"controller": "user", "controller_command": ["python3"]}, {},
     "controller_command runs in a process of its own"),
    ("inprocess", {"mode": "realtime"}, {"rt_priority": 10}, "rt_priority: the inprocess engine"),
    ("inprocess", {}, {"foxglove": object()}, "foxglove: the inprocess engine"),
    ("composed", {"kill_controller_at": 0.1}, {}, "kill_controller_at needs the nodes in separate processes"),
    ("composed", {}, {"pin_cpus": True}, "pin_cpus places separate node processes"),
    ("composed", {"controller": "user", "controller_command": ["python3"]}, {},
     "controller_command runs in a process of its own beside the others: engine processes, not composed"),
    ("processes", {}, {"rt_priority": 10}, "rt_priority sets the scheduling of a realtime run"),
    ("processes", {"mode": "realtime"}, {"rt_priority": 100}, "rt_priority must be 0..99, got 100"),
    ("gazebo", {}, {}, "engine must be one of offline, batched, inprocess, composed, processes"),
])
def test_an_option_the_engine_cannot_honour_is_refused_before_anything_starts(nothing_starts, tmp_path, engine,
                                                                              settings, options, message):
    with pytest.raises(ScenarioError) as error:
        engines.run(Scenario(duration=0.5, **settings), engine, str(tmp_path / "x.mcap"), RunOptions(**options))
    assert str(error.value).startswith(message) and "\n" not in str(error.value)
    assert "--" not in str(error.value)  # the setting's name, not a flag
    assert not os.path.exists(tmp_path / "x.mcap")


def test_the_cli_says_the_flag_and_reserves_no_file(tmp_path, monkeypatch, capsys):
    from quartercar_cli.main import main

    monkeypatch.chdir(tmp_path)  # where the default recording would be reserved
    assert main(["simulate", "--engine", "offline", "--rt-priority", "5"]) == 2
    assert capsys.readouterr().err.strip() == "quartercar: error: --rt-priority: the offline engine runs lockstep " \
                                              "with no processes"
    assert not (tmp_path / "runs").exists() or list((tmp_path / "runs").iterdir()) == []


def test_a_scenario_is_immutable_and_its_specs_are_built_per_run():
    sets = {"kp": 1000.0}
    scenario = Scenario(duration=1.0, sets=sets, swaps=[(0.5, "pi")])
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.profile = "sine"
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.duration = 2.0
    sets["kp"] = 1.0  # the caller's dict is not the scenario's
    assert scenario.sets == {"kp": 1000.0} and scenario.swaps == ((0.5, "pi"),)
    for change in (lambda: scenario.sets.__setitem__("aero_downforce", 1), lambda: scenario.sets.update(kp=-1.0),
                   lambda: scenario.sets.pop("kp"), lambda: scenario.right_road.setdefault("amplitude", 0.0)):
        with pytest.raises(TypeError, match="a Scenario is immutable"):
            change()  # past its checks, a value set here would reach the nodes unchecked
    assert scenario.sets == {"kp": 1000.0} and pickle.loads(pickle.dumps(scenario)) == scenario  # the pool's way
    assert dataclasses.replace(scenario, sets={**scenario.sets, "kp": 900.0}).sets == {"kp": 900.0}
    first = {spec.name: spec for spec in scenario.nodes(run_id="abc")}
    assert first["plant"].parameters["run_id"] == "abc" and first["plant"].parameters["autostart"] is False
    first["plant"].parameters["mode"] = "realtime"  # an engine's copy: the next run's specs are new
    again = {spec.name: spec for spec in scenario.nodes(autostart=True)}
    assert "run_id" not in again["plant"].parameters and again["plant"].parameters["mode"] == "lockstep"
    assert again["plant"].parameters["autostart"] is True
    assert "stop_after_run" not in scenario.recorder("a.mcap").parameters
    assert scenario.recorder("a.mcap", stopped_by_engine=True).parameters["stop_after_run"] is False
    assert "use_sim_time" not in scenario.recorder("a.mcap", sim_clock=False).parameters


@pytest.mark.parametrize("settings,message,setting,name,flags", [
    ({"profile": "bumpy"}, "profile must be one of bump,", "profile", "", "--profile must be one of bump,"),
    ({"controller": "hinf"}, "controller must be one of", "controller", "", "--controller must be one of"),
    ({"sets": {"aero_downforce": 1}}, "aero_downforce: no node declares 'aero_downforce'", "sets", "aero_downforce",
     "--set aero_downforce: no node declares 'aero_downforce'"),
    ({"sets": {"kp": -1.0}}, "kp must be", "sets", "kp", "--set kp must be"),
    ({"sets": {"mode": "realtime"}}, "mode: the setting mode gives it", "sets", "mode", "--set mode: use --mode"),
    ({"duration": -1.0}, "duration must be a finite number > 0 s", "duration", "", "--duration must be a finite"),
    ({"time_step": float("inf")}, "time_step must be finite", "time_step", "", "--time-step must be finite"),
    ({"swaps": [(12.0, "pi")]}, "swaps 12.0:pi: TIME must be in [0, duration)", "swaps", "", "--swap 12.0:pi: TIME"),
    ({"kill_controller_at": 20.0}, "kill_controller_at 20.0: must be in [0, duration)", "kill_controller_at", "",
     "--kill-controller-at 20.0: must be"),
])
def test_scenario_errors_name_the_setting_and_the_cli_maps_it_to_its_flag(settings, message, setting, name, flags):
    from quartercar_cli.verb.simulate import in_flags

    with pytest.raises(ScenarioError) as error:
        Scenario(**settings)
    assert str(error.value).startswith(message) and "--" not in str(error.value)
    assert (error.value.setting, error.value.name) == (setting, name)
    assert in_flags(error.value).startswith(flags)


def test_the_python_api_raises_the_settings_name():
    with pytest.raises(ScenarioError, match="^profile must be one of"):
        quartercar.simulate(profile="bumpy")
    with pytest.raises(ScenarioError, match="^aero_downforce: no node declares"):
        quartercar.simulate(set={"aero_downforce": 1.0})


def test_the_start_protocols_names_live_in_the_contract():
    """contract.py names every topic of the start/stop protocol and the recorder's status keys; no other module
    of src/ spells them."""
    import pathlib
    import re

    from quartercar_common import contract

    root = pathlib.Path(__file__).resolve().parents[1] / "src"
    names = [contract.PLANT_START, contract.RECORDER_STATUS, contract.RECORDER_METADATA,
             contract.STATUS_MESSAGE_COUNTS, contract.STATUS_PUBLISHER_COUNTS, contract.STATUS_METADATA_RECORDS,
             contract.STATUS_LOST_MESSAGES]
    spelled = [f"{path.relative_to(root)}: {name}" for path in root.rglob("*.py")
               if "/test/" not in str(path) and path.name != "contract.py"
               for name in names if re.search(f"[\"']{re.escape(name)}[\"']", path.read_text())]
    assert spelled == []


def test_each_run_keeps_its_state_on_its_own_object(runner, tmp_path):
    runner.run(Scenario(duration=0.1), str(tmp_path / "a.mcap"))
    first = runner.current_run
    runner.run(Scenario(duration=0.1), str(tmp_path / "b.mcap"))
    second = runner.current_run
    assert first is not second and first.run_id != second.run_id
    assert first.events.final()["event"] == second.events.final()["event"] == "finished"
    assert first.status.output != second.status.output and first.status.recorded("/plant/joint_states") == 100
    per_run = {"_events", "_status", "_statuses", "_run_id", "_output", "_fifo_priority", "_realtime", "_cpus",
               "_recorder_environ", "_plant_slice", "current"}
    assert not per_run & set(vars(runner))  # the long-lived Runner keeps none of it


def test_the_api_and_the_cli_offer_every_engine_by_its_one_name():
    """quartercar.ENGINES is spelled out (import quartercar stays light); it must stay the dispatch's names."""
    import quartercar
    from quartercar_cli.verb import simulate

    assert set(quartercar.ENGINES) == set(engines.ENGINES) == set(simulate.ENGINES)
