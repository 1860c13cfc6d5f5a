"""The batched engine (quartercar_scenario.batched) against one-at-a-time offline runs: the same metrics and the
same trajectories for every controller it steps itself, the ones it runs design by design, a design that
diverges, and whatever the chunks; quartercar.simulate without output records nothing and gives the same Run; a
process's first small batches run on the plant's own engine with the same numbers, and without importing numba."""
import math
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest

import quartercar
from quartercar_scenario import batched
from quartercar_scenario.scenario import ScenarioError

batched.compiled_loop()  # every batch here on the compiled loop, however small (numba once loaded stays)

# a recording's and a clock's own (the compiled loop hosts no controller to time)
TIMINGS = {"wall_time_s", "steps_per_s", "recorded_fraction", "recording", "controller_compute_p50_us",
           "controller_compute_p99_us"}
SIGNALS = {"body": 1e-12, "wheel": 1e-12, "road": 1e-12, "force": 1e-9, "body_acceleration": 1e-9}


def assert_same(result, reference: quartercar.Run) -> None:
    """Every metric within 1e-9 (relative, for the large ones), the trajectory within 1e-12 m."""
    assert set(result.metrics) == set(reference.metrics)
    for key, expected in reference.metrics.items():
        got = result.metrics[key]
        if key in TIMINGS:
            continue
        if isinstance(expected, float) and not isinstance(expected, bool):
            assert got == pytest.approx(expected, rel=1e-9, abs=1e-9), key
        else:
            assert got == expected, key
    for name, tolerance in SIGNALS.items():
        np.testing.assert_allclose(getattr(result.run, name), getattr(reference, name), rtol=0, atol=tolerance,
                                   err_msg=name)


def offline(common: dict, design: dict) -> quartercar.Run:
    """The design alone on the offline engine, recorded and loaded back, as `quartercar simulate` runs it."""
    with tempfile.TemporaryDirectory() as scratch:
        return quartercar.simulate(**{**common, "set": {**common.get("set", {}), **design}}, engine="offline",
                                   output=os.path.join(scratch, "run.mcap"))


CASES = [
    ("pid", "iso8608", {"road_class": "C"},
     [{"suspension_stiffness": 12e3, "suspension_damping": 800.0, "kp": 3000.0, "ki": 0.0, "kd": 900.0},
      {"suspension_stiffness": 35e3, "suspension_damping": 3500.0, "kp": 500.0, "ki": 40e3, "kd": 50.0,
       "output_limit": 150.0, "anti_windup": "back_calculation", "back_calculation_gain": 20.0},
      {"measurement": "suspension_deflection", "control_period": 0.0025, "output_limit": 300.0},
      {"seed": 7, "derivative_filter": 30.0, "setpoint": 0.002}]),
    ("pi", "bump", {}, [{"ki": 60e3, "output_limit": 400.0}, {"anti_windup": "none", "output_limit": 400.0}]),
    ("skyhook", "iso8608", {"road_class": "D"},
     [{"sky_damping": 2500.0}, {"semi_active": True, "semi_active_max_damping": 1500.0},
      {"semi_active": True, "actuator_time_constant": 0.02, "actuator_rate_limit": 2e4}]),
    ("hybrid", "sine", {}, [{"blend": 0.3, "ground_damping": 3000.0}, {"actuator_rate_limit": 5e3}]),
    ("groundhook", "bump", {}, [{"ground_damping": 1000.0, "actuator_force_limit": 80.0}]),
    ("lqr", "iso8608", {"road_class": "C"},
     [{"suspension_stiffness": 25e3, "tire_deflection_weight": 1e5}, {"control_period": 0.004,
                                                                      "actuator_time_constant": 1 / 60}]),
    ("passive", "step", {}, [{"constant_force": 1500.0, "sprung_mass": 250.0}, {"tire_damping": 100.0}]),
]


@pytest.mark.parametrize("controller,profile,sets,designs", CASES, ids=[c[0] for c in CASES])
def test_designs_equal_one_at_a_time_offline_runs(controller, profile, sets, designs):
    common = {"profile": profile, "controller": controller, "duration": 1.2, "set": sets}
    results = quartercar.simulate_batch(designs, trajectories=True, **common)
    assert [r.settings for r in results] == designs
    for design, result in zip(designs, results):
        reference = offline(common, design)
        assert reference.metrics["status"] == "finished" and reference.metrics["steps"] == 1200
        assert_same(result, reference)


def test_a_diverging_design_stops_where_the_offline_run_does():
    common = {"profile": "step", "controller": "passive", "duration": 2.0}
    # a held force lifts the body by F / ks: 1 m here, beyond the plant's divergence_limit (clamped to its limit)
    unstable = {"constant_force": 6000.0, "actuator_force_limit": 5000.0, "suspension_stiffness": 5000.0}
    stable, diverged = quartercar.simulate_batch([{}, unstable], trajectories=True, **common)
    reference = offline(common, unstable)
    assert reference.metrics["status"] == "diverged" and reference.metrics["steps"] < 2000
    assert reference.metrics["clamped_forces"] == reference.metrics["steps"]
    assert diverged.metrics["status"] == "diverged" and diverged.metrics["divergence"].startswith("state diverged")
    assert_same(diverged, reference)
    assert stable.metrics["status"] == "finished" and stable.metrics["steps"] == 2000


def test_the_sensor_model_runs_design_by_design_with_the_same_numbers():
    common = {"profile": "bump", "controller": "pid", "duration": 1.0,
              "set": {"sensor_delay_steps": 2, "sensor_position_noise_std": 1e-4, "sensor_seed": 4}}
    designs = [{"kp": 4000.0}, {"sensor_seed": 9}]
    scenario = batched.designs_scenario(common)
    assert not any(d.batched for d in batched.Batch(scenario, designs).designs)
    for design, result in zip(designs, quartercar.simulate_batch(designs, trajectories=True, **common)):
        assert_same(result, offline(common, design))


def test_chunks_give_the_same_results(monkeypatch):
    rng = np.random.default_rng(5)
    designs = [{"suspension_stiffness": float(rng.uniform(1e4, 4e4)), "kp": float(rng.uniform(0, 5e3)),
                "kd": float(rng.uniform(0, 1e3))} for _ in range(7)]
    common = {"profile": "iso8608", "controller": "pid", "duration": 1.0}
    whole = quartercar.simulate_batch(designs, **common)
    assert all(r.run is None for r in whole)  # trajectories only on request
    monkeypatch.setattr(batched, "CHUNK_BYTES", 2 * 8 * 8 * 1000)  # two designs a chunk
    chunked = quartercar.simulate_batch(designs, **common)
    for a, b in zip(whole, chunked):
        assert {k: v for k, v in a.metrics.items() if k not in TIMINGS} == \
               {k: v for k, v in b.metrics.items() if k not in TIMINGS}
    assert len({r.metrics["rms_body_accel_mps2"] for r in whole}) == len(designs)


@pytest.mark.parametrize("design,words", [({"no_such_setting": 1.0}, "no_such_setting"),
                                          ({"sky_damping": 100.0}, "no node of this run declares it"),
                                          ({"suspension_stiffness": -5.0}, "suspension_stiffness")])
def test_a_bad_design_is_refused_naming_the_setting(design, words):
    with pytest.raises(ScenarioError, match=words):
        quartercar.simulate_batch([{}, design], profile="step", controller="pid", duration=0.1)


def test_simulate_without_output_records_nothing_and_gives_the_recorded_numbers(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    common = {"profile": "bump", "controller": "pid", "duration": 1.0, "set": {"kd": 700.0}}
    run = quartercar.simulate(**common)
    recorded = quartercar.simulate(**common, output=str(tmp_path / "run.mcap"))
    assert run.recording is None and os.listdir(tmp_path) == ["run.mcap"]
    assert run.metrics["recorded_fraction"] == {}
    assert run.metrics["steps_per_s"] > 0 and math.isfinite(run.metrics["wall_time_s"])
    assert run.parameters == recorded.parameters
    assert_same(batched.DesignResult({}, run.metrics, run), recorded)


def test_nonlinear_corner_designs_run_design_by_design_with_the_same_numbers():
    common = {"profile": "bump", "controller": "skyhook", "duration": 1.0, "set": {"amplitude": 0.12}}
    designs = [{"tire_lift_off": True, "suspension_stiffness": 30e3}, {"bump_stop_clearance": 0.02},
               {"suspension_damping_rebound": 3000.0}, {"suspension_stiffness": 30e3}]
    scenario = batched.designs_scenario(common)
    assert [d.batched for d in batched.Batch(scenario, designs).designs] == [False, False, False, True]
    results = quartercar.simulate_batch(designs, trajectories=True, **common)
    for design, result in zip(designs, results):
        assert_same(result, offline(common, design))
    # the corner changed the runs: each differs from the linear car's
    linear = results[3].metrics["peak_body_accel_mps2"]
    assert all(r.metrics["peak_body_accel_mps2"] != linear for r in results[:3])


def test_a_subclass_that_changes_a_built_in_law_is_not_taken_for_it():
    from quartercar_controller.interface import Hosted
    from quartercar_controller.pid import PiController, PidController, PidSettings
    from quartercar_controller.skyhook import SkyhookController

    class Doubled(PidController):
        def update(self, body_displacement, wheel_displacement=0.0):
            return 2.0 * super().update(body_displacement, wheel_displacement)

    class Louder(SkyhookController):
        def desired_force(self, body_velocity, wheel_velocity):
            return 2.0 * super().desired_force(body_velocity, wheel_velocity)

    assert batched._kind(Hosted(PiController, PiController.Parameters(), 1e-3)) == batched.layout.KIND_PID
    assert batched._kind(Hosted(Doubled, PidSettings(), 1e-3)) is None
    assert batched._kind(Hosted(SkyhookController, SkyhookController.Parameters(), 1e-3)) == batched.layout.KIND_HOOK
    assert batched._kind(Hosted(Louder, SkyhookController.Parameters(), 1e-3)) is None


def test_the_plant_engine_gives_a_small_batch_the_compiled_loops_numbers(monkeypatch):
    common = {"profile": "iso8608", "controller": "pid", "duration": 1.0, "set": {"road_class": "C"}}
    designs = [{"suspension_stiffness": 15e3, "kp": 2000.0, "kd": 400.0}, {"output_limit": 80.0, "ki": 9e3}]
    compiled = quartercar.simulate_batch(designs, trajectories=True, **common)
    monkeypatch.setattr(batched, "_compiled_loop_pays", lambda car_steps: False)
    alone = quartercar.simulate_batch(designs, trajectories=True, **common)
    for a, b in zip(compiled, alone):
        for name in ("t", "body", "wheel", "road", "force", "body_acceleration"):
            np.testing.assert_array_equal(getattr(a.run, name), getattr(b.run, name), err_msg=name)
        clock = {"wall_time_s", "steps_per_s"}  # all the two differ in
        assert {k: v for k, v in a.metrics.items() if k not in clock} == \
               {k: v for k, v in b.metrics.items() if k not in clock}
    assert alone[0].metrics["controller_compute_p50_us"] is None  # untimed, as the compiled loop


def test_a_short_run_does_not_import_numba_and_a_large_batch_does():
    script = """
import sys, quartercar
run = quartercar.simulate(profile="step", controller="pid", duration=2.0)
assert run.metrics["steps"] == 2000 and "numba" not in sys.modules, sorted(m for m in sys.modules if "numba" in m)[:3]
results = quartercar.simulate_batch([{"kp": 100.0 * i} for i in range(30)], profile="step", duration=2.0)
assert "numba" in sys.modules and results[0].metrics["controller_compute_p50_us"] is None
print("ok")
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]
