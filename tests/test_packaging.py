"""The workspace as colcon and docker see it: ROS packages, executables, params files."""
import os
import re
import subprocess

import yaml
from ament_index_python.packages import get_package_prefix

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


def test_compose_services_run_executables_that_exist():
    with open(os.path.join(ROOT, "docker", "compose.yaml"), encoding="utf-8") as stream:
        compose = yaml.safe_load(stream)
    targets = [t for service in compose["services"].values() for t in ros2_run_targets(service["command"])]
    assert {pkg for pkg, _ in targets} == {"road_profile", "quartercar_controller", "quartercar_recording",
                                           "quartercar_plant"}
    for package, executable in targets:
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
    for name in ("mcap", "mcap-ros2-support", "control", "tqdm", "dask", "distributed", "cryptography", "argcomplete",
                 "foxglove-sdk"):
        assert f"{name}=={pins[name]}" in dockerfile, name
