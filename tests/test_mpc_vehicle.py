"""The MPC and the LQ preview per corner of a half and a full car, through the nodes in lockstep: a rear corner's
road ahead is its track's a wheelbase delay late (before the run has a preview that old, the first one moved back),
as the offline engine gives it, so the node run is the offline run; and every corner's compute times are recorded
and pooled into the run's compute-time metrics."""
import numpy as np
import pytest

from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_common import contract
from quartercar_plant.vehicles import CORNERS, VehicleParameters
from quartercar_recording.reader import read_recording
from quartercar_scenario.offline import controller_for
from quartercar_scenario.scenario import Scenario
from road_profile.preview import PreviewSettings, RoadPreview, moved_preview
from road_profile.roads import make_road

DT = 1e-3
# The offline reference's controllers, each designed on its own corner's quarter car (the controller's own defaults
# are another, heavier car's): what the nodes get by default.
MODEL = ("sprung_mass", "unsprung_mass", "suspension_stiffness", "suspension_damping", "tire_stiffness", "tire_damping")
# At 10 m/s the rear wheels meet the road 1.778 m / 10 m/s = 178 steps (rounded) after the front ones: a bump at 0.05 s
# is inside the rear's 0.2 s of preview from its first steps on, while its track's preview is not that old yet.
HALF = {"model": "half", "start_time": 0.05, "preview_time": 0.2}
FULL = {"model": "full", "start_time": 0.05, "preview_time": 0.2, "preview_delay": 0.01, "preview_noise_std": 1e-4,
        "preview_seed": 3}


def corner_model(corner: str) -> dict:
    quarter = VehicleParameters().quarter_car(corner.split("_")[0])
    return {name: getattr(quarter, name) for name in MODEL}


def node_run(runner, tmp_path, controller: str, sets: dict, right: dict | None = None) -> str:
    """The run on the composed engine (every node in one container process), lockstep: its recording. Each corner's
    controller gets its corner's quarter car from the scenario (tests/test_corner_models.py), as the reference's."""
    scenario = Scenario(profile="bump", controller=controller, duration=1.0, sets=sets, right_road=right or {})
    result = runner.run(scenario, str(tmp_path / f"{sets['model']}.mcap"), composed=True)
    assert result.status == "finished"
    return result.output


def offline_run(controller: str, sets: dict, roads: list):
    model = sets["model"]
    controllers = [controller_for(controller, {**sets, **corner_model(corner)}, DT) for corner in CORNERS[model]]
    return run_vehicle_offline(model, VehicleParameters(), roads, controllers, 1.0, DT, vehicle_speed=10.0,
                               preview=PreviewSettings.pick(sets))


def assert_same_run(recording: str, ref) -> None:
    v = load_run(recording).vehicle
    assert v.time_s.size == 1000
    np.testing.assert_allclose(v.force_n, ref.force_n, rtol=0, atol=1e-6)
    np.testing.assert_allclose(v.body_position, ref.body_position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(v.wheel_displacement_m, ref.wheel_displacement_m, rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def half_car(runner, tmp_path_factory):
    return node_run(runner, tmp_path_factory.mktemp("half"), "mpc", HALF)


def test_a_half_cars_rear_mpc_gets_its_tracks_preview_a_wheelbase_delay_late(half_car):
    ref = offline_run("mpc", HALF, [make_road("bump", start_time=0.05)])
    assert np.max(ref.road_m[:, 1]) > 0.04 and np.max(np.abs(ref.force_n[:, 1])) > 100.0  # the rear met the bump
    assert_same_run(half_car, ref)


def test_every_corners_compute_times_are_recorded_and_pooled(half_car):
    topics = read_recording(half_car).topics
    times = [topics[contract.actuator_compute_time_topic(corner)]["data"] for corner in CORNERS["half"]]
    assert [t.size for t in times] == [1000, 1000]
    pooled = np.concatenate(times)
    metrics = metrics_of(load_run(half_car))
    assert metrics["controller_compute_p99_us"] == np.percentile(pooled, 99) * 1e6
    assert metrics["controller_compute_p50_us"] == np.percentile(pooled, 50) * 1e6


def test_a_full_cars_rear_lq_preview_with_a_noisy_late_sensor_is_the_offline_run(runner, tmp_path):
    node = node_run(runner, tmp_path, "lq_preview", FULL, {"amplitude": 0.03})
    ref = offline_run("lq_preview", FULL, [make_road("bump", start_time=0.05),
                                           make_road("bump", start_time=0.05, amplitude=0.03)])
    assert np.max(np.abs(ref.force_n[:, 2:])) > 100.0  # the rear corners' answers to the bump
    assert_same_run(node, ref)
    assert [read_recording(node).message_counts[contract.actuator_compute_time_topic(c)]
            for c in CORNERS["full"]] == [1000] * 4


def test_before_its_first_step_a_preview_is_the_first_one_moved_back():
    """What a rear corner sees while its track's preview is younger than the wheelbase delay: independent of
    RoadPreview's own arithmetic, the heights the road ahead of the rear wheel has while the car stood on the first."""
    heights = lambda t: 0.01 + np.asarray(t)  # noqa: E731 - a road that rises 1 mm per ms
    preview = RoadPreview(heights, 1_000_000, PreviewSettings(preview_time=0.005))
    assert preview.heights(0) == pytest.approx([0.01, 0.011, 0.012, 0.013, 0.014, 0.015])
    assert preview.heights(-2) == pytest.approx([0.01, 0.01, 0.01, 0.011, 0.012, 0.013])
    assert preview.heights(-9) == pytest.approx([0.01] * 6)
    noisy = RoadPreview(heights, 1_000_000, PreviewSettings(preview_time=0.005, preview_noise_std=1e-3))
    assert noisy.heights(-2) == moved_preview(noisy.heights(0), -2)  # the first preview's noise, moved back
    assert moved_preview((1.0, 2.0, 3.0), 1) == (2.0, 3.0) and moved_preview((1.0, 2.0, 3.0), 5) == (3.0,)
