"""The metrics of a batch, computed once per chunk of designs (quartercar_analysis.run.Runs): each design's figures
equal the same metric of that design alone and independent formulas on its samples; the row functions equal the
one-run ones row by row (step road, a row without an IMU, parameters changed during a run); a user's metric with no
chunk form still gives its figures in simulate_batch, computed design by design, and one with a chunk form runs once
per chunk."""
import numpy as np
import pytest
from scipy import signal

import quartercar
from quartercar_analysis import run as registry
from quartercar_analysis.comfort import wk_sos
from quartercar_analysis.metrics import run_metrics, run_metrics_rows
from quartercar_analysis.run import Runs, chunked, compute_metrics
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_scenario import batched
from road_profile.roads import pick_road

batched.compiled_loop()  # the designs in chunks however few (a process's first small batches run one by one)

COMMON = {"profile": "iso8608", "controller": "pid", "duration": 1.5, "set": {"road_class": "C"}}
DESIGNS = [{"suspension_stiffness": 12e3, "suspension_damping": 700.0, "kp": 4000.0, "ki": 2e4, "kd": 300.0},
           {"suspension_stiffness": 38e3, "suspension_damping": 3800.0, "kp": 0.0, "ki": 0.0, "kd": 0.0},
           {"suspension_stiffness": 21e3, "suspension_damping": 1500.0, "kp": 1500.0, "ki": 5e3, "kd": 900.0,
            "sprung_mass": 260.0, "tire_damping": 150.0}]
SKIP = {"wall_time_s", "steps_per_s"}  # the batch's clock, shared by its chunk


@pytest.fixture(scope="module")
def batch():
    return quartercar.simulate_batch(DESIGNS, trajectories=True, **COMMON)


def test_each_design_of_a_chunk_has_the_figures_of_its_run_alone(batch):
    for result in batch:
        alone = compute_metrics(result.run)  # every metric on this design's Run only: a chunk of one
        assert set(alone) | {"status", "recording"} == set(result.metrics)
        for key, value in alone.items():
            if isinstance(value, float) and key not in SKIP:
                assert result.metrics[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
            elif key not in SKIP:
                assert result.metrics[key] == value, key
    assert len({r.metrics["weighted_rms_body_accel_mps2"] for r in batch}) == len(DESIGNS)


def test_each_design_of_a_chunk_has_the_figures_of_independent_formulas(batch):
    for design, result in zip(DESIGNS, batch):
        p = QuarterCarParameters(**{k: v for k, v in design.items() if k in QuarterCarParameters.names()})
        run, m = result.run, result.metrics
        x1, x2, x3, force, accel = run.body, run.wheel, run.road, run.force, run.body_acceleration
        v1, v2 = run.data.trajectory.body_velocity_mps, run.data.trajectory.wheel_velocity_mps
        assert m["rms_body_accel_mps2"] == pytest.approx(np.sqrt(np.mean(accel ** 2)), rel=1e-12)
        weighted = signal.sosfilt(wk_sos(1000.0), accel)  # one record through scipy alone
        assert m["weighted_rms_body_accel_mps2"] == pytest.approx(np.sqrt(np.mean(weighted ** 2)), rel=1e-12)
        assert m["vdv_body_accel_mps1_75"] == pytest.approx((np.sum(weighted ** 4) * 1e-3) ** 0.25, rel=1e-12)
        assert m["max_dynamic_tire_load_pct"] == pytest.approx(
            100 * np.max(np.abs(p.tire_stiffness * (x3 - x2))) / ((p.sprung_mass + p.unsprung_mass) * STANDARD_GRAVITY),
            rel=1e-12)
        # the LQR's default weights on the true state: w_a a1^2 + w_s (x1 - x2)^2 + w_t (x2 - x3)^2 + w_F F^2
        a1 = (-p.suspension_stiffness * (x1 - x2) - p.suspension_damping * (v1 - v2) + force) / p.sprung_mass
        cost = a1 ** 2 + 400.0 * (x1 - x2) ** 2 + 1e4 * (x2 - x3) ** 2 + 1e-6 * force ** 2
        assert m["control_cost"] == pytest.approx(np.mean(cost), rel=1e-9)
        # the tire's total force at both ends of each step, with that step's road slope
        slope = np.diff(x3) / 1e-3
        total = [p.static_tire_load_n + p.tire_stiffness * (x3[s] - x2[s]) + p.tire_damping * (slope - v2[s])
                 for s in (slice(None, -1), slice(1, None))]
        assert m["peak_tire_force_n"] == pytest.approx(max(np.max(total[0]), np.max(total[1])), rel=1e-12)


def test_the_row_functions_equal_the_one_run_functions_row_by_row():
    rng = np.random.default_rng(3)
    t = np.arange(3000) * 1e-3
    road = pick_road("step", {"amplitude": 0.05, "start_time": 0.5})
    x3 = np.where(t >= 0.5, 0.05, 0.0)
    x1 = np.array([0.05 * (1 - np.exp(-(t - 0.5).clip(0) / tau)) * (t >= 0.5) for tau in (0.05, 0.2, 0.4)])
    x2 = x1 * 0.3 + rng.normal(0, 1e-4, x1.shape)
    accel = rng.normal(0, 1.0, x1.shape)
    accel[1] = np.nan  # no IMU on the second run: its comfort figures are None, the others' are not
    force = rng.normal(0, 100.0, x1.shape)
    params = [QuarterCarParameters(), QuarterCarParameters(tire_stiffness=150e3),
              QuarterCarParameters(sprung_mass=250.0)]
    rows = run_metrics_rows(t, x1, x2, accel, force, np.tile(x3, (3, 1)), params, [road] * 3)
    kt = np.where(t < 1.0, 200e3, 180e3)  # the third run's tire changed during it
    changed = run_metrics_rows(t, x1, x2, accel, force, np.tile(x3, (3, 1)), params, [road] * 3,
                               tire_stiffness=np.array([np.full(t.size, p.tire_stiffness) for p in params[:2]] + [kt]),
                               static_tire_load_n=np.array([[p.static_tire_load_n] for p in params]))
    for i, p in enumerate(params):
        assert rows[i] == pytest.approx(run_metrics(t, x1[i], x2[i], accel[i], force[i], x3, p, road))
        assert changed[i] == pytest.approx(run_metrics(t, x1[i], x2[i], accel[i], force[i], x3, p, road,
                                                       tire_stiffness=kt if i == 2 else None))
    assert rows[0]["rise_time_s"] is not None and rows[2]["settling_time_s"] != rows[0]["settling_time_s"]
    assert rows[1]["weighted_rms_body_accel_mps2"] is None and rows[0]["weighted_rms_body_accel_mps2"] > 0
    assert changed[2]["max_dynamic_tire_force_n"] != rows[2]["max_dynamic_tire_force_n"]


def test_a_users_metric_without_a_chunk_form_is_in_the_batch_design_by_design(monkeypatch):
    seen = []

    def body_energy(run):  # a plain function of a Run, as the registry's docstring shows
        seen.append(run)
        mass = run.parameters["plant"]["sprung_mass"]
        return {"body_energy_j": float(0.5 * mass * np.mean(run.data.trajectory.body_velocity_mps ** 2))}

    @chunked
    def peak_road(runs: Runs):
        calls.append(len(runs))
        return [{"peak_road_m": v} for v in np.max(np.abs(runs.trajectory.road_m), axis=1).tolist()]

    calls = []
    functions = {**registry.metric_functions(), "zz_energy": (body_energy, "someone"), "zz_road": (peak_road, "else")}
    monkeypatch.setattr(registry, "metric_functions", lambda: functions)
    designs = [{"sprung_mass": m} for m in (250.0, 300.0, 350.0)]
    results = quartercar.simulate_batch(designs, trajectories=True, profile="bump", controller="passive", duration=1.0)
    assert len(seen) == 3 and calls == [3]  # design by design, and once for the chunk
    for design, result in zip(designs, results):
        v1 = result.run.data.trajectory.body_velocity_mps
        assert result.metrics["body_energy_j"] == pytest.approx(0.5 * design["sprung_mass"] * np.mean(v1 ** 2))
        assert result.metrics["peak_road_m"] == pytest.approx(np.max(np.abs(result.run.road)))
        assert peak_road(result.run) == {"peak_road_m": result.metrics["peak_road_m"]}  # of one run: its chunk of one
    assert len({r.metrics["body_energy_j"] for r in results}) == 3
    assert results[0].run.parameters["plant"]["sprung_mass"] == 250.0 and isinstance(results[0].run.parameters, dict)


def test_a_chunk_form_that_gives_the_wrong_number_of_rows_is_named(monkeypatch):
    functions = {**registry.metric_functions(), "short": (chunked(lambda runs: [{}]), "someone")}
    monkeypatch.setattr(registry, "metric_functions", lambda: functions)
    with pytest.raises(registry.MetricError, match="metric 'short'.s chunk form must return a list of 2 dicts"):
        quartercar.simulate_batch([{}, {"kp": 100.0}], profile="step", controller="pid", duration=0.2)
