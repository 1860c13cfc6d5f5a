"""LQR: the gain against python-control, the design model against scipy, stability and optimality."""
import control
import numpy as np
import pytest
import scipy.signal

from quartercar_analysis.offline import run_offline
from quartercar_controller.lqr import LqrController, LqrSettings, design, stage_cost
from quartercar_controller.passive import PassiveController
from quartercar_controller.pid import GainError
from quartercar_plant.model import QuarterCarParameters, physical_state_space
from road_profile.roads import make_road

OTHER = QuarterCarParameters(sprung_mass=250.0, unsprung_mass=35.0, suspension_stiffness=25000.0,
                             suspension_damping=1800.0, tire_stiffness=150000.0, tire_damping=300.0)
SETTINGS = [LqrSettings(), LqrSettings(body_acceleration_weight=0.0, force_weight=1e-8, body_velocity_weight=10.0),
            LqrSettings(tire_deflection_weight=1e6, wheel_velocity_weight=1.0)]


def z_model_from_scipy(params, dt):
    """The z = [x1 - x2, v1, x2 - x3, v2] model written out by hand, discretized by scipy (ZOH on F)."""
    a, b, _, _ = physical_state_space(params)
    t = np.array([[1, 0, -1, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
    az, bz = t @ a @ np.linalg.inv(t), t @ b[:, :1]
    phi, gamma, *_ = scipy.signal.cont2discrete((az, bz, np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    return phi, gamma


@pytest.mark.parametrize("params", [QuarterCarParameters(), OTHER])
@pytest.mark.parametrize("dt", [1e-3, 5e-3])
def test_design_model_is_the_exact_zoh_discretization(params, dt):
    d = design(params, dt)
    phi, gamma = z_model_from_scipy(params, dt)
    np.testing.assert_allclose(d.phi, phi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.gamma, gamma, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("params", [QuarterCarParameters(), OTHER])
@pytest.mark.parametrize("settings", SETTINGS)
@pytest.mark.parametrize("dt", [1e-3, 5e-3])
def test_gain_equals_python_control_dlqr(params, settings, dt):
    d = design(params, dt, settings)
    k, s, poles = control.dlqr(d.phi, d.gamma, d.q, d.r, d.n)
    np.testing.assert_allclose(d.gain, np.asarray(k)[0], rtol=1e-8)
    np.testing.assert_allclose(d.riccati, s, rtol=1e-8)
    assert np.max(np.abs(d.closed_loop_poles)) < 1.0      # closed loop stable
    np.testing.assert_allclose(np.sort_complex(d.closed_loop_poles), np.sort_complex(poles), rtol=1e-8)


def test_cost_from_an_initial_state_is_the_riccati_value_and_minimal():
    """Sum of the stage costs under F = -K z from z0 equals z0' P z0; a detuned gain costs more."""
    params = QuarterCarParameters()
    d = design(params, 1e-3)
    z0 = np.array([0.0, 0.0, -0.05, 0.0])  # a 50 mm road step, seen as tire deflection

    def cost(gain):
        closed = d.phi - np.outer(d.gamma[:, 0], gain)
        zs = [z0]
        for _ in range(20000):  # 20 s: the slowest closed-loop mode (|pole| 0.9968) decays to 3e-28
            zs.append(closed @ zs[-1])
        zs = np.array(zs)
        return stage_cost(params, LqrSettings(), zs, -zs @ gain).sum()
    assert cost(d.gain) == pytest.approx(z0 @ d.riccati @ z0, rel=1e-9)
    for factor in (0.8, 1.2):
        assert cost(d.gain * factor) > cost(d.gain)


def test_lqr_lowers_the_cost_against_passive_on_the_step_road():
    params, road = QuarterCarParameters(), make_road("step")
    costs = {}
    for name, controller in {"passive": PassiveController(), "lqr": LqrController(params)}.items():
        run = run_offline(params, road, controller, 10.0)
        z = np.c_[run.body_displacement_m - run.wheel_displacement_m, run.body_velocity_mps,
                  run.wheel_displacement_m - run.road_m, run.wheel_velocity_mps]
        costs[name] = stage_cost(params, LqrSettings(), z, run.force_n).sum()
    # measured: passive 3739, LQR 1372
    assert costs["lqr"] < 0.5 * costs["passive"]


def test_update_is_minus_k_z_and_clamped():
    lqr = LqrController(settings=LqrSettings(output_limit=50.0))
    k = lqr.gain
    z = np.array([1e-4, -2e-3, 1e-5, 3e-3])
    assert lqr.update(*z) == pytest.approx(max(min(-k @ z, 50.0), -50.0))
    assert abs(lqr.update(0.1, 0.0, 0.0, 0.0)) == 50.0


@pytest.mark.parametrize("changes,message", [
    ({"force_weight": 0.0, "body_acceleration_weight": 0.0}, "force needs a cost"),
    ({"tire_deflection_weight": -1.0}, "tire_deflection_weight must be a finite number >= 0"),
    ({"suspension_travel_weight": float("inf")}, "suspension_travel_weight must be a finite number >= 0"),
])
def test_bad_weights_are_refused(changes, message):
    with pytest.raises(GainError, match=message):
        LqrSettings(**changes)


def test_bad_time_step_is_refused():
    with pytest.raises(GainError, match="time_step must be > 0"):
        LqrController(time_step=0.0)
