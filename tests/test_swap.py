"""Several controllers, one driving: bumpless switches, a killed controller, a controller joining later."""
import json
import os
import subprocess
import time

import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_analysis.recording_metrics import load_run
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_scenario.scenario import Scenario
from road_profile.roads import make_road


def force_jump_at(run, time_s):
    k = int(round(time_s / 1e-3))
    force = run.trajectory.force_n
    return abs(force[k + 1] - force[k])  # effort at t_k+1 is the first force of the new controller


def test_switch_from_pid_to_pi_is_bumpless(inprocess_runner, tmp_path):
    # Step road, PID on body displacement holding a steady force (about -ks h), switch to PI at 2.5 s.
    runner = inprocess_runner  # composed: the switch's numbers, not the process boundary
    bumpless = load_run(runner.run(Scenario(profile="step", controller="pid", duration=3.0, swaps=[(2.5, "pi")]),
                                   str(tmp_path / "bumpless.mcap")).output)
    naive = load_run(runner.run(Scenario(profile="step", controller="pid", duration=3.0, swaps=[(2.5, "pi")],
                                         sets={"bumpless": False}), str(tmp_path / "naive.mcap")).output)
    switched = [{k: v for k, v in e.items() if k != "run_id"} for e in bumpless.events if e["event"] == "switched"]
    assert switched == [{"event": "switched", "step": 2500, "time_s": 2.5, "previous": "pid_controller",
                         "active": "pi_controller"}]
    held = bumpless.trajectory.force_n[2500]
    assert abs(held) > 500.0                       # the PID really holds a steady force
    jump, naive_jump = force_jump_at(bumpless, 2.5), force_jump_at(naive, 2.5)
    assert naive_jump > 500.0                      # a fresh PI integrator starts near 0 N
    assert jump * 10 <= naive_jump
    assert np.all(np.isfinite(bumpless.trajectory.force_n))


def test_killed_controller_falls_back_to_passive_until_another_is_selected(runner, tmp_path):
    # The PID killed 0.1 s into its answer to the step (at 0.5 s), passive selected 0.2 s later (sim time: in
    # lockstep the plant waits for the answer, so the kill is noticed at the step it happened at).
    scenario = Scenario(profile="step", controller="pid", duration=1.0, swaps=[(0.8, "passive")],
                        sets={"constant_force": 100.0}, kill_controller_at=0.6)
    run = load_run(runner.run(scenario, str(tmp_path / "kill.mcap")).output)
    lost = [e for e in run.events if e["event"] == "controller_lost"]
    assert len(lost) == 1 and lost[0]["controller"] == "pid_controller"
    k_lost = lost[0]["step"]
    force = run.trajectory.force_n
    assert k_lost >= 600                           # killed once the sim time reached 0.6 s
    assert "pid_controller exited with code -9" in lost[0]["message"]
    # The PID drove every step up to the one the plant was waiting for when simulate told it the process was gone.
    reference = run_offline(QuarterCarParameters(), make_road("step"), PidController(PidSettings()), 1.0)
    assert np.max(np.abs(force[:k_lost + 1] - reference.force_n[:k_lost + 1])) < 1e-6
    assert k_lost + 1 < 801 and np.all(force[k_lost + 1:801] == 0.0)   # passive fallback, the plant kept integrating
    assert np.all(force[801:] == 100.0)           # the selected passive controller took over
    assert run.trajectory.time_s.size == 1000
    assert run.finished["controller_timeouts"] == 0   # no wait for answer_timeout


@pytest.fixture
def live_loop():
    """A lockstep loop started by hand from separate terminals (here: processes)."""
    env = dict(os.environ)
    started = []

    def start(*args):
        started.append(subprocess.Popen(["ros2", "run", *args], env=env, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL))

    yield start
    for process in started:
        process.terminate()
    for process in started:
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()


def quartercar_switch(capsys, *args):
    """`quartercar switch ARGS` in this process (its own context and node, as the command's process): (exit code,
    stdout, stderr)."""
    from quartercar_cli.main import main

    capsys.readouterr()
    code = main(["switch", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_controller_started_later_can_be_selected(live_loop, tmp_path, capsys):
    import rclpy
    from std_msgs.msg import String

    from quartercar_common import contract

    live_loop("road_profile", "road_node", "--ros-args", "-p", "use_sim_time:=true")
    live_loop("quartercar_controller", "pid_controller", "--ros-args", "-p", "use_sim_time:=true")
    live_loop("quartercar_plant", "plant_node", "--ros-args", "-p", "duration:=600.0",
              "-p", "active_controller:=pid_controller")
    live_loop("quartercar_controller", "pi_controller", "--ros-args", "-r", "__node:=pid2",
              "-p", "use_sim_time:=true")
    own_context = not rclpy.ok()  # the module's runner may already hold rclpy
    if own_context:
        rclpy.init()
    node = rclpy.create_node("swap_test")
    events = []
    node.create_subscription(String, contract.PLANT_EVENTS, lambda m: events.append(json.loads(m.data)),
                             contract.latched_qos())
    try:
        deadline = time.monotonic() + 30
        while not any(e["event"] == "started" for e in events) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        while "/pid2" not in [f"/{n}" for n in node.get_node_names()] and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        code, out, err = quartercar_switch(capsys, "pid2")
        assert code == 0, err
        assert "active controller -> pid2" in out
        while not any(e["event"] == "switched" for e in events) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        switched = next(e for e in events if e["event"] == "switched")
        assert switched["previous"] == "pid_controller" and switched["active"] == "pid2"
        code, _, err = quartercar_switch(capsys, "bad name!")
        assert code == 2 and "active_controller must be a node name" in err
        code, _, err = quartercar_switch(capsys, "pid3")
        assert code == 2
        assert err.strip() == "quartercar: error: switch refused: active_controller: no node 'pid3' in this ROS domain"
    finally:
        node.destroy_node()
        if own_context:
            rclpy.try_shutdown()


def test_realtime_watchdog_notices_a_killed_controller(realtime_slot, runner, tmp_path):
    # 0.1 s instead of the default 20 ms: a loaded test machine must not trip it before the kill.
    scenario = Scenario(profile="step", controller="pid", duration=1.0, mode="realtime", kill_controller_at=0.5,
                        sets={"watchdog_timeout": 0.1})
    run = load_run(runner.run(scenario, str(tmp_path / "rt-kill.mcap")).output)
    lost = [e for e in run.events if e["event"] == "controller_lost"]
    assert len(lost) == 1 and "watchdog_timeout=0.1 s" in lost[0]["message"]
    k = lost[0]["step"]
    force = run.trajectory.force_n
    assert run.finished["controller_timeouts"] == 1   # the watchdog, not a process exit, noticed it
    # The controller's last answer was held while it was silent, the fallback's 0 N from the event's step on.
    assert force[k - 1] != 0.0
    assert np.all(force[k:] == 0.0)
    assert run.trajectory.time_s.size == 1000    # it kept integrating
