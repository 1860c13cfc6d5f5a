"""A built-in controller is one entry-point line in setup.py: its executable and its label follow from it."""
import os
from importlib.metadata import distribution
from pathlib import Path

import pytest
import setuptools

from quartercar_common.settings import with_defaults
from quartercar_controller.pid import PidController, PidSettings
from quartercar_controller.skyhook import HybridController, HybridSettings

SETUP_PY = Path(__file__).resolve().parents[1] / "setup.py"
NODE_MAIN = "quartercar_controller.controller_node:main"
# The executables there were before they were derived, each a partial of the node's main.
EXECUTABLES_BEFORE = {"controller_node", "passive_controller", "p_controller", "pi_controller", "pid_controller",
                      "skyhook_controller", "groundhook_controller", "hybrid_controller", "lqr_controller"}
# The labels report.py wrote out by hand before they were derived from the Parameters' defaults.
LABELS_BEFORE = {"passive": "passive (0 N)", "p": "P 2044", "pi": "PI 2044/29116", "pid": "PID 2044/29116/500",
                 "report_pid": "report's PID, on x1 − x2", "skyhook": "skyhook 4000 N s/m",
                 "groundhook": "groundhook 2000 N s/m", "hybrid": "hybrid 0.5 sky + 0.5 ground", "lqr": "LQR",
                 "lq_preview": "LQ preview 0 s", "mpc": "MPC"}


def setup_entry_points(source: str) -> dict[str, list[str]]:
    """The entry points a setup.py source declares (setuptools.setup replaced by a recorder)."""
    seen = {}
    original = setuptools.setup
    setuptools.setup = lambda **kwargs: seen.update(kwargs)
    cwd = os.getcwd()
    try:
        os.chdir(SETUP_PY.parent)
        exec(compile(source, str(SETUP_PY), "exec"), {"__name__": "__main__"})
    finally:
        setuptools.setup, _ = original, os.chdir(cwd)
    return seen["entry_points"]


def scripts_by_name(lines) -> dict[str, str]:
    return {name.strip(): target.strip() for name, _, target in (line.partition("=") for line in lines)}


def test_every_registered_controller_has_its_executable_and_only_those():
    points = distribution("quartercar_controller").entry_points
    controllers = {p.name for p in points.select(group="quartercar.controllers")}
    scripts = {p.name: p.value for p in points.select(group="console_scripts")}
    assert scripts == {**{f"{name}_controller": NODE_MAIN for name in controllers}, "controller_node": NODE_MAIN}
    assert EXECUTABLES_BEFORE <= set(scripts)
    from ament_index_python.packages import get_package_prefix

    lib = Path(get_package_prefix("quartercar_controller")) / "lib" / "quartercar_controller"
    assert {path.name for path in lib.iterdir() if os.access(path, os.X_OK)} == set(scripts)


def test_one_entry_point_line_adds_its_executable():
    source = SETUP_PY.read_text()
    before = setup_entry_points(source)
    line = '    "mpc = quartercar_controller.mpc:Mpc",\n'
    assert source.count(line) == 1
    after = setup_entry_points(source.replace(line, line + '    "toy = toy_controller:Toy",\n'))
    assert after["quartercar.controllers"] == [*before["quartercar.controllers"], "toy = toy_controller:Toy"]
    assert scripts_by_name(after["console_scripts"]) == {**scripts_by_name(before["console_scripts"]),
                                                         "toy_controller": NODE_MAIN}


@pytest.mark.parametrize("path,controller", [
    ("/opt/ws/lib/quartercar_controller/pid_controller", "pid"),
    ("report_pid_controller", "report_pid"),
    ("/opt/ws/lib/quartercar_controller/controller_node", None),
    ("/src/quartercar_controller/controller_node.py", None),
    ("_controller", None),
])
def test_an_executable_preselects_the_controller_its_name_says(path, controller):
    from quartercar_controller.built_in import controller_of_executable

    assert controller_of_executable(path) == controller


def test_main_starts_the_controller_of_its_executable_unless_a_parameter_names_another(monkeypatch):
    from quartercar_controller import controller_node

    started = []
    monkeypatch.setattr(controller_node, "ControllerNode", started.append)
    monkeypatch.setattr(controller_node, "run_node", lambda make, args: make() or 0)
    for argv in (["/x/skyhook_controller"], ["/x/skyhook_controller", "--ros-args", "-p", "controller:=lqr"],
                 ["/x/controller_node"]):
        with pytest.raises(SystemExit):
            controller_node.main(argv)
    assert started == ["skyhook", "lqr", None]  # None: the node's default (pid) or its -p controller:=


def test_labels_are_those_written_out_before():
    from quartercar_controller import built_in

    assert set(built_in.names()) == set(LABELS_BEFORE)
    assert {name: built_in.label(name) for name in built_in.names()} == LABELS_BEFORE


def test_a_label_follows_the_parameters_defaults():
    from quartercar_controller.built_in import label_of

    class Stiffer(PidController):
        Parameters = with_defaults(PidSettings, "StifferSettings", "", kp=3000.0, kd=0.0)

    class SkyLeaning(HybridController):
        Parameters = with_defaults(HybridSettings, "SkyLeaningSettings", "", blend=0.75)

    class Unlabelled:
        Parameters = PidSettings

    assert label_of(Stiffer) == "PI 3000/29116"
    assert label_of(SkyLeaning) == "hybrid 0.75 sky + 0.25 ground"
    assert label_of(Unlabelled) is None
