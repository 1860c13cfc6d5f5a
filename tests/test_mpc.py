"""The constrained MPC with road preview (quartercar_controller.mpc) and the LQ preview (lq_preview.py), on the
offline engine: its model against the plant's own stepping, its feedforward against the classical augmented-state
LQ preview solved independently, its unconstrained answer against the LQR, its limits, and the issue's figures on
an ISO 8608 class C road at 10 m/s."""
import numpy as np
import pytest
import scipy.linalg

import quartercar
from quartercar_analysis.offline import run_offline
from quartercar_controller.interface import State, host
from quartercar_controller.lq_preview import LqPreview, LqPreviewParameters, road_gain
from quartercar_controller.lqr import LqrSettings, cost_matrices, design_model, stage_cost
from quartercar_controller.mpc import Mpc, MpcParameters
from quartercar_plant.model import QuarterCar, QuarterCarParameters
from road_profile.preview import PreviewSettings, RoadPreview, resample_preview
from road_profile.roads import make_road
from road_profile.sampling import BlockSampler

PLANT = QuarterCarParameters()
DT = 1e-3
CLASS_C = {"road_class": "C", "vehicle_speed": 10.0}
MPC_WEIGHTS = {"tire_deflection_weight": MpcParameters().tire_deflection_weight}  # the MPC's default weights


def design_state(x, road):
    return np.array([x[0] - x[2], x[1], x[2] - road, x[3]])


def test_the_road_model_is_the_plants_own_step():
    """z[k+1] = phi z + gamma F + road_gain (x3[k+1] - x3[k]) reproduces the plant's exact stepping."""
    phi, gamma = design_model(PLANT, DT)
    gain = road_gain(PLANT, DT)
    rng = np.random.default_rng(3)
    car = QuarterCar(PLANT, DT)
    road = 0.0
    z = design_state(car.state, road)
    for _ in range(200):
        force, next_road = rng.normal(0, 500), road + rng.normal(0, 1e-3)
        car.step(force, next_road)
        z = phi @ z + gamma[:, 0] * force + gain * (next_road - road)
        road = next_road
        np.testing.assert_allclose(z, design_state(car.state, road), atol=1e-12)


def augmented_preview_gain(steps: int, settings: LqrSettings) -> tuple[np.ndarray, np.ndarray]:
    """The classical LQ preview: the road's increments ahead as extra states (a shift register that ends in
    zeros, the road held after the preview), one DARE on the whole; (K on z, K on the increments)."""
    phi, gamma = design_model(PLANT, DT)
    q, r, n = cost_matrices(PLANT, settings)
    size = 4 + steps
    a = np.zeros((size, size))
    a[:4, :4] = phi
    a[:4, 4] = road_gain(PLANT, DT)
    a[4:-1, 5:] = np.eye(steps - 1)
    b = np.zeros((size, 1))
    b[:4] = gamma
    q_aug = scipy.linalg.block_diag(q, np.zeros((steps, steps)))
    n_aug = np.vstack([n, np.zeros((steps, 1))])
    p = scipy.linalg.solve_discrete_are(a, b, q_aug, r, s=n_aug)
    k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a + n_aug.T)[0]
    return k[:4], k[4:]


class AugmentedLqPreview:
    """F = -K z - K_d (x3[k+i+1] - x3[k+i]): the reference, from augmented_preview_gain."""

    needs_road = True

    def __init__(self, preview_time: float, settings: LqrSettings):
        self.preview_time = preview_time
        self.k, self.k_road = augmented_preview_gain(round(preview_time / DT), settings)

    def command(self, state: State) -> float:
        z = np.array([state.suspension_travel, state.v1, state.tire_deflection, state.v2])
        return float(-self.k @ z - self.k_road @ np.diff(np.asarray(state.preview)))


def test_the_feedforward_is_the_augmented_state_lq_preview():
    reference = AugmentedLqPreview(0.1, LqrSettings())
    ours = LqPreview(LqPreviewParameters(preview_time=0.1), DT)
    np.testing.assert_allclose(ours.core.gain, reference.k, rtol=1e-9)
    rng = np.random.default_rng(5)
    for _ in range(20):
        preview = tuple(np.cumsum(rng.normal(0, 1e-3, 101)))
        state = State(0.0, *rng.normal(0, 0.01, 2), *rng.normal(0, 0.1, 2), x3=preview[0], preview=preview)
        assert ours.command(state) == pytest.approx(reference.command(state), rel=1e-6, abs=1e-6)


def test_with_nothing_active_the_mpc_is_the_lqr_or_the_lq_preview_and_solves_no_qp():
    rng = np.random.default_rng(7)
    without = Mpc(MpcParameters(**MPC_WEIGHTS), DT)
    lqr = host("lqr", MPC_WEIGHTS, DT)
    ahead = Mpc(MpcParameters(preview_time=0.2), DT)
    lq_preview = LqPreview(LqPreviewParameters(preview_time=0.2, **MPC_WEIGHTS), DT)
    for _ in range(20):
        preview = tuple(np.cumsum(rng.normal(0, 2e-4, 201)))
        state = State(0.0, *rng.normal(0, 2e-3, 2), *rng.normal(0, 0.02, 2), x3=preview[0], preview=preview)
        assert without.command(state._replace(preview=())) == pytest.approx(lqr.command(state), rel=1e-9)
        without.previous = ahead.previous = 0.0  # within the rate limit's reach of the answer
        assert ahead.command(state) == pytest.approx(lq_preview.command(state), rel=1e-9, abs=1e-9)
        ahead.previous = 0.0
    assert without.core.solves == ahead.core.solves == 0


CORNER = {"tire_lift_off": True, "bump_stop_clearance": 0.05, "rebound_stop_clearance": 0.05}  # the plant's and
CONSTRAINED = {"road_class": "D", "vehicle_speed": 20.0, "output_limit": 2000.0, **CORNER, **MPC_WEIGHTS}  # the MPC's


def test_the_force_and_its_rate_stay_within_their_hard_limits():
    """The nonlinear corner on class D at 20 m/s with 2 kN and 50 kN/s: every answer within both, from a QP that
    always solves."""
    mpc = host("mpc", {**CONSTRAINED, "rate_limit": 5.0e4, "preview_time": 0.2}, DT)
    road = make_road("iso8608", road_class="D", vehicle_speed=20.0)
    run = run_offline(QuarterCarParameters(**CORNER), road, mpc, 4.0, preview=PreviewSettings(preview_time=0.2))
    assert np.max(np.abs(run.command_n)) <= 2000.0 + 1e-9
    assert np.max(np.abs(np.diff(run.command_n))) <= 5.0e4 * DT + 1e-9
    assert mpc.controller.core.solves > 100 and mpc.controller.core.failures == 0


def test_on_the_nonlinear_corner_the_mpc_meets_the_stops_and_leaves_the_road_less_than_the_clipped_lqr():
    """The issue's constrained case: stops at +-50 mm, tire lift-off, 2 kN, class D at 20 m/s (10 s): the MPC with
    0.2 s of preview has fewer stop contacts and less airborne time, at a Wk rms within 10 % of the clipped LQR's."""
    runs = {"lqr": ("lqr", CONSTRAINED), "mpc": ("mpc", {**CONSTRAINED, "preview_time": 0.2})}
    m = {name: quartercar.simulate("iso8608", controller, 10.0, {"seed": 1, **sets}, engine="offline").metrics
         for name, (controller, sets) in runs.items()}
    contacts = {name: m[name]["bump_stop_contacts"] + m[name]["rebound_stop_contacts"] for name in m}
    assert contacts["lqr"] >= 2 and contacts["mpc"] < contacts["lqr"]
    assert m["lqr"]["airborne_time_s"] > 0.1 and m["mpc"]["airborne_time_s"] < m["lqr"]["airborne_time_s"]
    assert m["mpc"]["weighted_rms_body_accel_mps2"] <= 1.10 * m["lqr"]["weighted_rms_body_accel_mps2"]
    assert m["mpc"]["peak_force_n"] <= 2000.0


def test_the_preview_sensor_holds_what_it_has_not_seen_and_its_noise_is_seeded():
    road = make_road("iso8608", **CLASS_C)
    heights = lambda t: road.height(t)  # noqa: E731
    exact = RoadPreview(heights, 1_000_000, PreviewSettings(preview_time=0.05))
    late = RoadPreview(heights, 1_000_000, PreviewSettings(preview_time=0.05, preview_delay=0.01))
    noisy = RoadPreview(heights, 1_000_000, PreviewSettings(preview_time=0.05, preview_noise_std=1e-3,
                                                            preview_seed=4))
    k = 1234
    samples = BlockSampler(heights, 1_000_000)  # the road node's own: a previewed height is the plant's sample
    assert exact.heights(k) == tuple(samples.height(k + i) for i in range(51))
    assert late.heights(k)[:41] == exact.heights(k)[:41] and set(late.heights(k)[40:]) == {exact.heights(k)[40]}
    noise = np.subtract(noisy.heights(k), exact.heights(k))
    assert 0.5e-3 < np.std(noise) < 2e-3 and noisy.heights(k) == noisy.heights(k) != noisy.heights(k + 1)
    assert resample_preview(tuple(range(11)), 1e-3, 2e-3, 0.01) == (0, 2, 4, 6, 8, 10)
    assert resample_preview((0.0, 1.0), 1e-3, 1e-3, 0.003) == (0.0, 1.0, 1.0, 1.0)


def lq_cost(run, settings: LqrSettings) -> float:
    z = np.column_stack([run.body_displacement_m - run.wheel_displacement_m, run.body_velocity_mps,
                         run.wheel_displacement_m - run.road_m, run.wheel_velocity_mps])
    return float(stage_cost(PLANT, settings, z, run.force_n).mean())


def test_the_mpcs_preview_gain_is_the_independent_lq_preview_references():
    """With nothing saturated, the cost the MPC saves with 0.2 s of preview is, within 2 %, what the
    augmented-state LQ preview of the same weights saves (class C, 10 m/s, 4 s)."""
    settings = LqrSettings(**MPC_WEIGHTS)
    road = make_road("iso8608", **CLASS_C)
    preview = PreviewSettings(preview_time=0.2)
    base = lq_cost(run_offline(PLANT, road, host("mpc", {}, DT), 4.0), settings)
    mpc = lq_cost(run_offline(PLANT, road, host("mpc", {"preview_time": 0.2}, DT), 4.0, preview=preview), settings)
    reference = lq_cost(run_offline(PLANT, road, AugmentedLqPreview(0.2, settings), 4.0, preview=preview), settings)
    gain, reference_gain = 1 - mpc / base, 1 - reference / base
    assert reference_gain > 0.1 and gain == pytest.approx(reference_gain, rel=0.02)


@pytest.fixture(scope="module")
def class_c():
    """The issue's runs: 10 s of class C at 10 m/s on the offline engine, at the MPC's weights."""
    runs = {"passive": ("passive", {}), "lqr": ("lqr", MPC_WEIGHTS), "mpc": ("mpc", {}),
            "mpc 0.2": ("mpc", {"preview_time": 0.2}), "mpc 0.5": ("mpc", {"preview_time": 0.5})}
    return {name: quartercar.simulate("iso8608", controller, 10.0, {**CLASS_C, **sets}, engine="offline").metrics
            for name, (controller, sets) in runs.items()}


def test_on_class_c_the_mpc_meets_the_issues_figures(class_c):
    wk = {name: m["weighted_rms_body_accel_mps2"] for name, m in class_c.items()}
    cost = {name: m["control_cost"] for name, m in class_c.items()}
    assert all(class_c[name]["peak_force_n"] <= MpcParameters().output_limit for name in ("mpc", "mpc 0.2", "mpc 0.5"))
    assert wk["mpc"] == pytest.approx(wk["lqr"], rel=0.10)
    assert cost["mpc"] == pytest.approx(cost["lqr"], rel=1e-6)  # the same weights: the LQR's own cost, reached
    assert cost["mpc 0.2"] <= 0.85 * cost["mpc"] and cost["mpc 0.5"] <= 0.80 * cost["mpc"]
    assert wk["mpc 0.2"] <= wk["mpc"] and wk["mpc 0.5"] <= wk["mpc"]
    assert wk["mpc 0.2"] <= 0.6 * wk["passive"] and wk["mpc 0.5"] <= 0.6 * wk["passive"]


def test_every_run_reports_its_controllers_compute_time(class_c):
    """The host times every force it asks for (the figures against the 300 us target: bench/mpc_qp_solvers.py);
    the batched engine's compiled loop, which steps passive and the LQR here, hosts no controller to time."""
    for name, metrics in class_c.items():
        if name.startswith("mpc"):
            assert 0 < metrics["controller_compute_p50_us"] <= metrics["controller_compute_p99_us"], name
        else:
            assert metrics["controller_compute_p50_us"] is None, name


class PreviewSpy:
    """A controller that wants 50 ms of the road ahead and keeps what it gets."""

    needs_road, preview_time = True, 0.05

    def __init__(self):
        self.previews = []

    def command(self, state: State) -> float:
        self.previews.append(state.preview)
        return 0.0


def test_a_rear_corner_sees_its_tracks_preview_a_wheelbase_delay_late():
    """Per corner on the half car (offline): the rear's road ahead is the front's from wheelbase / speed before, the
    road the rear wheel then meets."""
    from quartercar_analysis.vehicle_offline import run_vehicle_offline  # noqa: PLC0415
    from quartercar_plant.vehicles import VehicleParameters  # noqa: PLC0415

    front, rear = PreviewSpy(), PreviewSpy()
    params = VehicleParameters()
    run = run_vehicle_offline("half", params, [make_road("iso8608", **CLASS_C, start_time=0.0)], [front, rear], 0.5,
                              vehicle_speed=10.0, preview=PreviewSettings(preview_time=0.05))
    delay = round(params.wheelbase / 10.0 / DT)
    assert delay == 178 and len(front.previews[0]) == 51
    assert rear.previews[delay:] == front.previews[:-delay]
    # the rear wheel's own road, within the 0.2 step the delay is rounded by
    assert rear.previews[delay + 10][0] == pytest.approx(run.road_m[delay + 10, 1], abs=1e-4)
