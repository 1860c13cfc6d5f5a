"""The numerical core imports and runs with rclpy out of reach: plant, engine, controllers, roads,
metrics, loop analysis and the topic contract are plain modules under thin nodes."""
import subprocess
import sys

CORE = [
    "quartercar_common.contract", "quartercar_common.settings", "quartercar_common.cdr",
    "quartercar_common.yaml_file", "quartercar_common.params_file",
    "quartercar_plant.model", "quartercar_plant.vehicles", "quartercar_plant.stepping", "quartercar_plant.engine",
    "quartercar_plant.actuator", "quartercar_plant.sensors",
    "quartercar_controller.interface", "quartercar_controller.pid", "quartercar_controller.passive",
    "quartercar_controller.skyhook", "quartercar_controller.lqr", "quartercar_controller.schedule",
    "road_profile.profiles", "road_profile.iso8608", "road_profile.chirp", "road_profile.road_file",
    "quartercar_analysis.metrics", "quartercar_analysis.loop", "quartercar_analysis.offline",
    "quartercar_analysis.vehicle_offline", "quartercar_analysis.recording_metrics", "quartercar_analysis.comfort",
    "quartercar_foxglove.bridge_core", "quartercar_foxglove.urdf_tf",
]

# A meta-path finder that refuses every ROS client module: an import of one fails loudly.
SCRIPT = """
import importlib, sys

class NoRos:
    BLOCKED = ("rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "rosgraph_msgs", "builtin_interfaces")

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.BLOCKED:
            raise ImportError(f"{name} is blocked: the core must not need it")
        return None

sys.meta_path.insert(0, NoRos())
for module in sys.argv[1:]:
    importlib.import_module(module)

from quartercar_analysis.offline import run_offline
from quartercar_controller.interface import host
from quartercar_plant.model import QuarterCarParameters
from road_profile.roads import make_road

run = run_offline(QuarterCarParameters(), make_road("step"), host("pid", {}, 1e-3), 1.0)
assert run.time_s.size == 1000 and run.body_displacement_m[-1] > 0.01, run.body_displacement_m[-1]
print("ok", sorted(m for m in sys.modules if m.split(".")[0] in NoRos.BLOCKED))
"""


def test_the_core_imports_and_runs_without_ros_client_modules():
    done = subprocess.run([sys.executable, "-c", SCRIPT, *CORE], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok []"
