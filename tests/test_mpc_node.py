"""The MPC with road preview through the nodes: the road node's /road/preview, the controller as its own process,
lockstep, gives the offline engine's forces exactly, and the recording carries the controller's compute times."""
import numpy as np

import quartercar
from quartercar_common import contract
from quartercar_recording.reader import read_recording

SETS = {"road_class": "C", "vehicle_speed": 10.0, "start_time": 0.1, "preview_time": 0.2, "preview_noise_std": 1e-4,
        "preview_seed": 3}


def forces(path: str) -> np.ndarray:
    return read_recording(path, topics=(contract.ACTUATOR_FORCE_STAMPED,)).topics[
        contract.ACTUATOR_FORCE_STAMPED]["effort"][:, 0]


def test_the_node_run_with_preview_is_the_offline_run(tmp_path):
    nodes = quartercar.simulate("iso8608", "mpc", 1.0, SETS, engine="processes", output=str(tmp_path / "nodes.mcap"))
    offline = quartercar.simulate("iso8608", "mpc", 1.0, SETS, engine="offline", output=str(tmp_path / "off.mcap"))
    node_forces = forces(nodes.recording)
    assert node_forces.size == 1000 and np.abs(node_forces).max() > 50.0  # the road moved it
    np.testing.assert_array_equal(node_forces, forces(offline.recording))
    assert nodes.metrics["control_cost"] == offline.metrics["control_cost"]
    times = read_recording(nodes.recording, topics=(contract.ACTUATOR_COMPUTE_TIME,)).topics[
        contract.ACTUATOR_COMPUTE_TIME]["data"]
    assert times.size == 1000 and nodes.metrics["controller_compute_p99_us"] == np.percentile(times, 99) * 1e6
