"""The workspace as colcon and docker see it: ROS packages, executables, params files."""
import os
import re
import shlex
import subprocess

import yaml
from ament_index_python.packages import get_package_prefix

from quartercar_cli.main import build_parser
from quartercar_common import contract

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = {"quartercar_plant", "quartercar_controller", "road_profile", "quartercar_recording",
            "quartercar_analysis", "quartercar_common", "quartercar_cli", "quartercar_scenario", "quartercar_ros2cli",
            "quartercar_foxglove", "quartercar"}


def test_colcon_sees_every_package_as_ament_python():
    out = subprocess.run(["colcon", "list", "--base-paths", os.path.join(ROOT, "src")],
                         capture_output=True, text=True, check=True).stdout
    listed = {line.split()[0]: line.split()[-1] for line in out.splitlines() if line.strip()}
    assert set(listed) == PACKAGES
    assert set(listed.values()) == {"(ros.ament_python)"}


def ros2_run_targets(command: list[str]):
    if command[:2] == ["ros2", "run"]:
        yield command[2], command[3]


def compose_services() -> dict:
    with open(os.path.join(ROOT, "docker", "compose.yaml"), encoding="utf-8") as stream:
        return yaml.safe_load(stream)["services"]


def test_compose_services_run_executables_that_exist():
    compose = {"services": compose_services()}
    targets = [t for service in compose["services"].values() for t in ros2_run_targets(service["command"])]
    assert {pkg for pkg, _ in targets} == {"road_profile", "quartercar_controller", "quartercar_recording",
                                           "quartercar_plant", "robot_state_publisher"}
    for package, executable in targets:
        if package == "robot_state_publisher":  # the image's (ros:jazzy is ros-base), not installable here
            continue
        assert os.access(os.path.join(get_package_prefix(package), "lib", package, executable), os.X_OK), executable
    for service in compose["services"].values():
        for arg in service["command"]:
            match = re.match(r"/ws/install/(\w+)/share/\1/(.+)", arg)
            if match:  # a params file the image installs
                share = os.path.join(get_package_prefix(match.group(1)), "share", match.group(1))
                assert os.path.isfile(os.path.join(share, match.group(2))), arg


def test_dockerfile_builds_the_workspace_with_colcon_on_jazzy():
    with open(os.path.join(ROOT, "docker", "Dockerfile"), encoding="utf-8") as stream:
        dockerfile = stream.read()
    assert dockerfile.startswith("#") and "FROM ros:jazzy" in dockerfile
    assert "colcon build" in dockerfile and "--system-site-packages" in dockerfile
    cmd = re.search(r'CMD \["ros2", "run", "(\w+)", "(\w+)"\]', dockerfile)
    assert cmd and os.access(os.path.join(get_package_prefix(cmd.group(1)), "lib", cmd.group(1), cmd.group(2)),
                             os.X_OK)
    # The image's Python packages that apt does not give, pinned as requirements.txt pins them (sweep needs Dask).
    with open(os.path.join(ROOT, "requirements.txt"), encoding="utf-8") as stream:
        pins = dict(line.split("#")[0].strip().split("==") for line in stream if "==" in line.split("#")[0])
    for name in ("mcap", "mcap-ros2-support", "control", "tqdm", "markdown", "dask", "distributed", "cryptography",
                 "argcomplete", "foxglove-sdk"):
        assert f"{name}=={pins[name]}" in dockerfile, name


def ros_args(command: list[str]) -> tuple[dict, dict, list[str]]:
    """(-p name:=value, -r from:=to, --params-file paths) of a ros2 run command."""
    params, remaps, files = {}, {}, []
    for flag, value in zip(command, command[1:]):
        if flag in ("-p", "-r"):
            name, _, text = value.partition(":=")
            (params if flag == "-p" else remaps)[name] = text
        elif flag == "--params-file":
            files.append(value)
    return params, remaps, files


def test_compose_state_publishers_get_the_plants_urdf_and_its_topics():
    services = compose_services()
    publishers = {name: s for name, s in services.items()
                  if s["command"][:3] == ["ros2", "run", "robot_state_publisher"]}
    assert set(publishers) == {"robot_state_publisher", "road_state_publisher"}
    topics = set()
    for name, service in publishers.items():
        params, remaps, files = ros_args(service["command"])
        # The entrypoint writes the plant's URDF to QUARTERCAR_URDF_PARAMS once the plant is up: its params file.
        assert files == [service["environment"]["QUARTERCAR_URDF_PARAMS"]], name
        assert "plant" in service["depends_on"] and params["use_sim_time"] == "true"
        assert remaps.get("__node", "robot_state_publisher") == name
        assert remaps["robot_description"] == f"/{name}/robot_description"  # the plant's topic stays the plant's
        topics.add(remaps["joint_states"])
        assert service["environment"]["ROS_DOMAIN_ID"] == services["plant"]["environment"]["ROS_DOMAIN_ID"]
    assert topics == {contract.PLANT_JOINT_STATES, contract.PLANT_ROAD}
    # The plant (autostart) starts once every reader of its state is matched, the recorder's included.
    readers = [n for n, s in services.items() if n in ("controller", "recorder")
               or ros_args(s["command"])[1].get("joint_states") == contract.PLANT_JOINT_STATES]
    assert int(ros_args(services["plant"]["command"])[0]["min_state_subscribers"]) == len(readers) == 3
    with open(os.path.join(ROOT, "docker", "Dockerfile"), encoding="utf-8") as stream:
        assert "ros-jazzy-robot-state-publisher" in stream.read()


def test_the_entrypoint_writes_the_urdf_params_with_the_real_cli():
    with open(os.path.join(ROOT, "docker", "entrypoint.sh"), encoding="utf-8") as stream:
        lines = [line.strip() for line in stream if line.strip().startswith("quartercar urdf")]
    (line,) = lines
    argv = [a.replace("$QUARTERCAR_URDF_PARAMS", "/tmp/robot_description.yaml") for a in shlex.split(line)[1:]]
    args = build_parser("urdf").parse_args(argv)
    assert args.topic and args.params_file == "/tmp/robot_description.yaml" and args.timeout > 0
