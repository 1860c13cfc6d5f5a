"""Each node runs with `ros2 run`; bad input at start-up is one clear line and a non-zero exit. `ros2 run` finds the
node's installed executable and replaces itself with it (os.execvp), so what the user sees is that executable's
exit code and stderr: the bad-parameter cases start the executable ros2 run finds directly (one interpreter each,
not two), the other cases go through `ros2 run` itself."""
import subprocess
import time

import pytest


def ros2_run(*args, timeout=30):
    return subprocess.run(["ros2", "run", *args], capture_output=True, text=True, timeout=timeout)


BAD_PARAMETERS = [
    ("quartercar_plant", "plant_node", ["-p", "sprung_mass:=-300.0"], "sprung_mass must be > 0, got -300.0"),
    ("quartercar_plant", "plant_node", ["-p", "time_step:=0.0"], "time_step must be > 0"),
    ("quartercar_plant", "plant_node", ["-p", "tire_stiffness:=stiff"], "tire_stiffness must be a number"),
    ("quartercar_plant", "plant_node", ["-p", "mode:=fast"], "mode must be one of lockstep, realtime, got 'fast'"),
    ("road_profile", "road_node", ["-p", "profile:=cobbles"], "profile must be one of"),
    ("quartercar_controller", "pid_controller", ["-p", "kp:=-1.0"], "kp must be a finite number >= 0 N/m, got -1.0"),
    ("quartercar_controller", "pid_controller", ["-p", "measurement:=wheel"], "measurement must be one of"),
    ("quartercar_controller", "hybrid_controller", ["-p", "blend:=2"], "blend must be in [0, 1], got 2.0"),
    ("quartercar_controller", "lqr_controller", ["-p", "force_weight:=0.0", "-p", "body_acceleration_weight:=0.0"],
     "the force needs a cost"),
    ("quartercar_controller", "skyhook_controller", ["-p", "control_period:=-1.0"],
     "control_period must be a finite number >= 0 s"),
    ("quartercar_plant", "plant_node", ["-p", "sensor_delay_steps:=-1"], "sensor_delay_steps must be an integer >= 0"),
    ("quartercar_recording", "recorder_node", [], "parameter 'output' (path of the .mcap file) is required"),
    ("quartercar_recording", "recorder_node", ["-p", "output:=/proc/no/such/run.mcap"], "/proc/no"),
]


@pytest.fixture(scope="module")
def bad_parameter_runs():
    """Every case's executable at once, as `ros2 run` would exec it: each is a start-up that fails, and they need
    not wait for each other."""
    from quartercar_scenario.executables import find_executable

    processes = [subprocess.Popen([find_executable(package, executable), "--ros-args", *arguments],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for package, executable, arguments, _ in BAD_PARAMETERS]
    try:
        yield [(p, *p.communicate(timeout=60)) for p in processes]
    finally:
        for p in processes:
            if p.poll() is None:
                p.kill()
                p.communicate()


@pytest.mark.parametrize("case", range(len(BAD_PARAMETERS)), ids=lambda i: BAD_PARAMETERS[i][3])
def test_bad_parameters_exit_non_zero_with_one_line(bad_parameter_runs, case):
    message = BAD_PARAMETERS[case][3]
    process, stdout, stderr = bad_parameter_runs[case]
    assert process.returncode == 2
    assert message in stderr
    assert "Traceback" not in stderr + stdout
    assert len([line for line in stderr.splitlines() if "error" in line]) == 1


@pytest.mark.parametrize("package,executable", [("quartercar_controller", "pid_controller"),
                                                ("quartercar_recording", "recorder_node")])
def test_malformed_params_file_names_file_and_line(tmp_path, package, executable):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    kp: [1, 2\n    ki: 3\n")
    result = ros2_run(package, executable, "--ros-args", "--params-file", str(bad))
    assert result.returncode == 2
    assert f"{bad}:" in result.stderr and "malformed YAML" in result.stderr
    assert "Traceback" not in result.stderr


def test_ros2_run_reports_unknown_package_and_executable():
    assert "Package 'no_such_pkg' not found" in ros2_run("no_such_pkg", "x").stderr
    assert "No executable found" in ros2_run("quartercar_plant", "no_such_exe").stderr


def test_the_report_presets_are_declared_once_as_registered_controllers():
    from quartercar_controller.interface import controller_class
    gains = {name: {g: getattr(controller_class(name).Parameters(), g) for g in ("kp", "ki", "kd")}
             for name in ("p", "pi", "pid")}
    assert gains["p"] == {"kp": 2044.0, "ki": 0.0, "kd": 0.0}
    assert gains["pi"] == {"kp": 2044.0, "ki": 29116.0, "kd": 0.0}
    assert gains["pid"] == {"kp": 2044.0, "ki": 29116.0, "kd": 500.0}


def test_a_controller_given_a_state_without_the_wheel_exits_2_with_one_line():
    import rclpy
    from sensor_msgs.msg import JointState

    from quartercar_common import contract

    controller = subprocess.Popen(["ros2", "run", "quartercar_controller", "pid_controller"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("short_state", context=context)
    publisher = node.create_publisher(JointState, contract.PLANT_JOINT_STATES, contract.loop_qos())
    try:
        state = JointState(name=["body"], position=[0.01], velocity=[0.0], effort=[0.0])
        deadline = time.monotonic() + 30
        while controller.poll() is None and time.monotonic() < deadline:
            publisher.publish(state)  # until the controller has matched and read one: it then exits
            try:
                controller.wait(0.1)
            except subprocess.TimeoutExpired:
                pass
        _, stderr = controller.communicate(timeout=10)
    finally:
        if controller.poll() is None:
            controller.kill()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert controller.returncode == 2
    assert stderr.strip().endswith("/plant/joint_states with 1 position(s): a quarter car's state is [body, wheel]")
    assert "Traceback" not in stderr and len([line for line in stderr.splitlines() if "error" in line]) == 1
