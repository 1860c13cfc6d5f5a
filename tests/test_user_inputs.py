"""What a user types and the files they give, refused up front with one line and exit 2, or read as meant:
YAML 1.2 numbers, YAML bombs in bounded memory and time, values checked by the nodes' own rules, run and road
file sizes bounded, an unused --set warned about, --road-from's length, the Python API's argument types."""
import argparse
import json
import resource
import subprocess
import sys
import time

import pytest
from cli_in_process import main_captured

import quartercar
from quartercar_cli.verb import simulate
from quartercar_common.params_file import read_params_file
from quartercar_recording.reader import read_recording
from quartercar_scenario.scenario_file import load_scenario

MEMORY_CAP = 1 << 30  # bytes of address space a refused input may take


def capped():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def run(*command, timeout=60, cap=True):
    """A command, under the memory cap unless cap is False: (exit code, stdout, stderr, seconds)."""
    start = time.monotonic()
    result = subprocess.run(list(command), capture_output=True, text=True, timeout=timeout,
                            preexec_fn=capped if cap else None)
    return result.returncode, result.stdout, result.stderr, time.monotonic() - start


def here(*arguments):
    """`quartercar ARGUMENTS` through main() in this process, for input refused before any process starts (and the
    offline engine's runs, which start none): (exit code, stdout, stderr, seconds), as run() gives them. The
    refusals that must hold in bounded memory stay under run()'s cap in a process of their own."""
    start = time.monotonic()
    result = main_captured(*arguments)
    return result.returncode, result.stdout, result.stderr, time.monotonic() - start


def error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def billion_laughs(head: str = "", indent: str = "") -> str:
    lines = [f'{indent}a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    lines += [f"{indent}a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    return head + "\n".join(lines) + "\n"


@pytest.fixture
def bombs(tmp_path):
    scenario = tmp_path / "bomb-scenario.yaml"
    scenario.write_text(billion_laughs("duration: 1.0\nset:\n", "  "))
    params = tmp_path / "bomb-params.yaml"
    params.write_text(billion_laughs("/**:\n  ros__parameters:\n", "    "))
    deep = tmp_path / "deep.yaml"
    deep.write_text("set:\n" + "".join("  " * i + f"k{i}:\n" for i in range(1, 1000)) + "  " * 1000 + "x: 1\n")
    return scenario, params, deep


def test_a_billion_laughs_to_scenario_or_params_is_one_line_and_exit_2(bombs):
    scenario, params, deep = bombs
    code, _, err, seconds = run("quartercar", "simulate", "--scenario", str(scenario))
    assert (code, error_line(err)) == (
        2, f"quartercar: error: {scenario}:8: malformed YAML: more than 100000 values once the aliases are expanded")
    assert seconds < 20
    code, _, err, _ = run("quartercar", "simulate", "--params", str(params), "--engine", "offline")
    assert (code, error_line(err)) == (2, f"quartercar: error: {params}:4: malformed YAML: an alias (*NAME): a ROS "
                                          "params file may hold none (rcl refuses them)")
    code, _, err, _ = run("quartercar", "simulate", "--scenario", str(deep))
    assert (code, error_line(err)) == (2, f"quartercar: error: {deep}:100: malformed YAML: nested deeper than 100 "
                                          "levels")


def test_a_billion_laughs_to_a_nodes_params_file_is_one_line_and_exit_2(bombs):
    _, params, _ = bombs
    code, _, err, seconds = run("ros2", "run", "quartercar_plant", "plant_node", "--ros-args", "--params-file",
                                str(params))
    assert (code, error_line(err)) == (2, f"plant_node: error: {params}:4: malformed YAML: an alias (*NAME): a ROS "
                                          "params file may hold none (rcl refuses them)")
    assert seconds < 20


def recorded_parameters(path) -> dict:
    return {k: json.loads(v) for k, v in read_recording(str(path)).metadata["quartercar.parameters.pid_controller"]
            .items()}


def test_scientific_notation_in_set_is_a_number(tmp_path):
    output = tmp_path / "run.mcap"
    code, _, err, _ = here("simulate", "--engine", "offline", "--duration", "0.05", "--set", "kp=1e4",
                           "--set", "output_limit=1.0e12", "--output", str(output), "--json")
    assert code == 0, err
    recorded = recorded_parameters(output)
    assert (recorded["kp"], recorded["output_limit"]) == (1e4, 1e12)


@pytest.mark.parametrize("item,argument", [("kp=1e4", "kp:=10000.0"), ("kp=1.0e4", "kp:=10000.0"),
                                           ("output_limit=1e12", "output_limit:=1000000000000.0"),
                                           ("kd=1_000", "kd:=1000"), ("ki=2.5E+3", "ki:=2500.0")])
def test_a_set_number_reaches_the_node_as_a_number(item, argument):
    scenario = simulate.Scenario(sets=simulate.parse_sets([item]))
    assert argument in scenario.controller_spec("pid", {}).ros_args()


def test_scientific_notation_in_scenario_and_params_files_is_a_number(tmp_path):
    params = tmp_path / "gains.yaml"
    params.write_text("/**:\n  ros__parameters:\n    kp: 1e4\n    kd: 1.0e+3\n")
    scenario = tmp_path / "run.yaml"
    scenario.write_text("duration: 5e-2\ntime_step: 5E-4\nset: {ki: 2.5e4}\nparams: [gains.yaml]\n")
    loaded = load_scenario(str(scenario))
    assert (loaded.duration, loaded.time_step, loaded.sets) == (0.05, 5e-4, {"ki": 2.5e4})
    assert read_params_file(str(params)) == {"/**": {"kp": 1e4, "kd": 1e3}}


def test_a_bad_value_in_a_scenario_file_names_its_line(tmp_path):
    scenario = tmp_path / "run.yaml"
    scenario.write_text("duration: 1e-1\nset:\n  kp: 3e3\n  sprung_mass: 1.0e-308\n")
    code, _, err, _ = here("simulate", "--scenario", str(scenario))
    assert (code, error_line(err)) == (2, f"quartercar: error: {scenario}:4: set sprung_mass=1e-308 is below "
                                          "2.225e-308 in magnitude, the smallest number ROS reads as one (rcl reads "
                                          "it as text)")


@pytest.mark.parametrize("item,message", [
    ("kp=-1e4", "--set kp must be a finite number >= 0 N/m, got -10000.0"),
    ("kp=1e4x", "--set kp must be a finite number >= 0 N/m, got '1e4x'"),
    ("sprung_mass=1.0e-308", "--set sprung_mass=1e-308 is below 2.225e-308 in magnitude, the smallest number ROS "
                             "reads as one (rcl reads it as text)"),
    ("sprung_mass=1e400", "--set sprung_mass must be finite, got inf")])
def test_a_bad_set_value_is_refused_up_front_by_the_nodes_rule(item, message):
    code, out, err, seconds = here("simulate", "--set", item, "--duration", "1")
    assert (code, error_line(err)) == (2, f"quartercar: error: {message}")
    assert "ROS domain" not in out and seconds < 20  # no node was started


def test_a_params_file_value_is_checked_up_front_by_the_same_rule(tmp_path):
    params = tmp_path / "tiny.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sky_damping: 2000.0\n    sprung_mass: 3.0e-310\n")
    code, out, err, seconds = here("simulate", "--params", str(params), "--controller", "skyhook")
    assert (code, error_line(err)) == (2, f"quartercar: error: {params}:4: sprung_mass=3e-310 is below 2.225e-308 in "
                                          "magnitude, the smallest number ROS reads as one (rcl reads it as text)")
    assert "ROS domain" not in out and seconds < 20
    params.write_text("plant:\n  ros__parameters:\n    tire_stiffness: -5\n")
    code, _, err, _ = here("simulate", "--params", str(params), "--controller", "skyhook")
    assert (code, error_line(err)) == (2, f"quartercar: error: {params}:3: tire_stiffness must be > 0, got -5.0")


def test_a_run_whose_steps_would_not_fit_the_memory_cap_is_refused_up_front():
    code, out, err, seconds = run("quartercar", "simulate", "--time-step", "1e-9")
    assert (code, error_line(err)) == (2, "quartercar: error: --duration 10 s is 1e+10 steps of 1e-09 s, "
                                          "about 9.31e+03 GiB at 1000 B a step: over the 4 GiB a run may take "
                                          "($QUARTERCAR_MAX_RUN_BYTES raises it)")
    assert "ROS domain" not in out and seconds < 20


def test_a_road_file_over_the_size_cap_is_refused_up_front(tmp_path):
    road = tmp_path / "huge.csv"
    with open(road, "wb") as stream:
        stream.truncate(65 * 2**20)  # sparse: the size is what is checked, before anything is read
    code, out, err, seconds = here("simulate", "--profile", "file", "--set", f"road_file={road}")
    assert (code, error_line(err)) == (2, f"quartercar: error: road: {road}: over the 67,108,864 bytes a road file "
                                          "may have (and at most 1,000,000 rows)")
    assert "ROS domain" not in out and seconds < 20


def test_a_set_that_no_node_of_the_run_declares_is_warned_about(tmp_path):
    code, _, err, _ = here("simulate", "--engine", "offline", "--duration", "0.05", "--set", "sky_damping=100",
                           "--controller", "pid", "--output", str(tmp_path / "run.mcap"), "--json")
    assert code == 0
    assert err.strip().splitlines() == [
        "quartercar: warning: --set sky_damping is ignored: no node of this run declares it (declared by "
        "hybrid_controller, skyhook_controller; this run has road, plant, pid_controller)"]
    with pytest.warns(UserWarning, match="^sky_damping is ignored"):
        quartercar.simulate(controller="pid", duration=0.05, set={"sky_damping": 100})


def test_an_unregistered_controller_is_one_line_naming_the_registered_ones():
    code, _, err, _ = run("ros2", "run", "quartercar_controller", "controller_node", "--ros-args", "-p",
                          "controller:=pdi")
    assert (code, error_line(err)) == (2, "controller_node: error: no controller 'pdi' is registered (entry points "
                                          "quartercar.controllers); registered: groundhook, hybrid, lq_preview, lqr, "
                                          "mpc, p, passive, pi, pid, report_pid, skyhook")


@pytest.mark.parametrize("arguments,message", [
    ({"duration": "10s"}, "duration must be a number of seconds, got str '10s'"),
    ({"time_step": "1ms"}, "time_step must be a number of seconds, got str '1ms'"),
    ({"duration": None}, "duration must be a number of seconds, got NoneType None"),
    ({"set": [("kp", 1.0)]}, "set must be a dict of parameter names to values, got list [('kp', 1.0)]")])
def test_the_python_api_names_the_argument_of_the_wrong_type(arguments, message):
    with pytest.raises(TypeError) as error:
        quartercar.simulate(**arguments)
    assert str(error.value) == message


def test_the_python_api_refuses_a_bad_set_value_by_the_nodes_rule():
    with pytest.raises(ValueError, match=r"^kp must be a finite number >= 0 N/m, got -1.0$"):
        quartercar.simulate(duration=0.05, set={"kp": -1.0})


@pytest.fixture(scope="module")
def half_second_recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("source") / "short.mcap"
    code, _, err, _ = here("simulate", "--engine", "offline", "--duration", "0.5", "--output", str(path))
    assert code == 0, err
    return path


def test_road_from_takes_the_recordings_length_unless_a_duration_is_given(half_second_recording, tmp_path):
    parser = argparse.ArgumentParser()
    simulate.add_arguments(parser)
    source = str(half_second_recording)
    assert simulate.scenario_from(parser.parse_args(["--road-from", source])).duration == pytest.approx(0.5)
    assert simulate.scenario_from(parser.parse_args(["--road-from", source, "--duration", "2"])).duration == 2.0
    assert simulate.scenario_from(parser.parse_args([])).duration == 10.0
    scenario = tmp_path / "replay.yaml"
    scenario.write_text(f"road_from: {source}\ncontroller: pi\n")
    assert simulate.scenario_from(parser.parse_args(["--scenario", str(scenario)])).duration == pytest.approx(0.5)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))


def test_a_node_that_refuses_its_parameters_at_start_up_ends_the_run_at_once(tmp_path):
    """rcl reads 1_000 as text (YAML 1.2 reads a number), so the plant exits 2 once started: simulate says so at
    once instead of waiting 30 s for parameters that will never come."""
    params = tmp_path / "mass.yaml"
    params.write_text("/**:\n  ros__parameters:\n    sprung_mass: 1_000\n")
    started = time.monotonic()
    done = subprocess.run(["quartercar", "simulate", "--duration", "1", "--params", str(params),
                           "--output", str(tmp_path / "run.mcap")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == ("quartercar: error: plant exited with code 2: plant_node: error: "
                                                    "sprung_mass must be a number, got str '1_000'")
    assert time.monotonic() - started < 25
