"""The plant against independent references: scipy lsim, ZOH theory and statics."""
import numpy as np
import pytest
import scipy.signal

from quartercar_plant.model import (
    ParameterError,
    QuarterCar,
    QuarterCarParameters,
    continuous_state_space,
    discretize,
    physical_state_space,
)

TABLE1 = QuarterCarParameters()
OTHER = QuarterCarParameters(sprung_mass=250.0, unsprung_mass=35.0, suspension_stiffness=25000.0,
                             suspension_damping=1800.0, tire_stiffness=150000.0, tire_damping=300.0)


def run_plant(params, time_step, road, force):
    car = QuarterCar(params, time_step)
    car.reset(road[0])
    states = [car.state]
    for k in range(len(road) - 1):
        car.step(force[k], road[k + 1])
        states.append(car.state)
    return np.array(states)


def road_samples(t):
    """A step, a ramp and a sine: every shape the road node produces."""
    return (0.05 * (t >= 0.3) + np.clip((t - 0.8) / 0.4, 0, 1) * 0.03
            + 0.02 * np.sin(2 * np.pi * 3.0 * t) * (t >= 1.5))


@pytest.mark.parametrize("params", [TABLE1, OTHER])
def test_road_response_equals_lsim_with_force_held(params):
    dt = 1e-3
    t = np.arange(0.0, 3.0, dt)
    road = road_samples(t)
    force = np.full_like(t, 400.0)  # held constant: lsim's linear interpolation is then exact
    ours = run_plant(params, dt, road, force)
    a, b = continuous_state_space(params)
    c = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    _, y, _ = scipy.signal.lsim((a, b, c, np.zeros((2, 2))), np.column_stack([force, road]), t)
    assert np.max(np.abs(ours[:, 0] - y[:, 0])) < 1e-9
    assert np.max(np.abs(ours[:, 2] - y[:, 1])) < 1e-9


def test_absorbed_realization_matches_the_textbook_transfer_function():
    # Road -> (x1, x2) of the physical model, where the road enters as kt x3 + ct x3',
    # must equal our realization whose only road input is x3, at every frequency.
    a, b, _, _ = physical_state_space(OTHER)
    ours_a, ours_b = continuous_state_space(OTHER)
    select = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    for w in np.logspace(-1, 3, 25):
        s = 1j * w
        textbook = select @ np.linalg.solve(s * np.eye(4) - a, b[:, 1] + s * b[:, 2])
        ours = select @ np.linalg.solve(s * np.eye(4) - ours_a, ours_b[:, 1])
        np.testing.assert_allclose(ours, textbook, rtol=1e-9)


@pytest.mark.parametrize("params", [TABLE1, OTHER])
def test_force_path_equals_zoh_discretization(params):
    dt = 1e-3
    a, b, _, _ = physical_state_space(params)
    phi, gamma, *_ = scipy.signal.cont2discrete((a, b[:, :1], np.eye(4), np.zeros((4, 1))), dt, method="zoh")
    rng = np.random.default_rng(1)
    force = rng.normal(0.0, 500.0, 2000)  # changes every step: ZOH theory, not lsim
    ours = run_plant(params, dt, np.zeros(2001), np.append(force, 0.0))
    x = np.zeros(4)
    expected = [x]
    for f in force:
        x = phi @ x + gamma[:, 0] * f
        expected.append(x)
    np.testing.assert_allclose(ours, np.array(expected), atol=1e-12)


def test_static_deflection_under_a_held_force():
    # F between the masses: the body rises F/ks; the tire carries no extra load, so the wheel stays.
    car = QuarterCar(TABLE1, 1e-3)
    for _ in range(20000):
        car.step(1000.0, 0.0)
    x1, v1, x2, v2 = car.state
    assert x1 == pytest.approx(1000.0 / 18000.0, abs=1e-9)
    assert x2 == pytest.approx(0.0, abs=1e-9)
    assert car.body_acceleration() == pytest.approx(0.0, abs=1e-9)


def test_raised_road_moves_both_masses_rigidly():
    car = QuarterCar(TABLE1, 1e-3)
    for _ in range(20000):
        car.step(0.0, 0.1)
    np.testing.assert_allclose(car.state, [0.1, 0.0, 0.1, 0.0], atol=1e-9)


def test_report_denominator():
    # The report's eq. 19/20 denominator for Table 1: Mb Mu (s^4 + 44 s^3 + 4084 s^2 + 15360 s + 216000).
    a, _ = continuous_state_space(TABLE1)
    np.testing.assert_allclose(np.poly(a), [1, 44, 4084, 15360, 216000], rtol=1e-9)


def test_exact_discretization_is_independent_of_the_step_size():
    t_end = 1.0
    coarse = run_plant(TABLE1, 1e-2, np.full(101, 0.05), np.full(101, 200.0))[-1]
    fine = run_plant(TABLE1, 1e-4, np.full(10001, 0.05), np.full(10001, 200.0))[-1]
    np.testing.assert_allclose(coarse, fine, atol=1e-12)
    del t_end


@pytest.mark.parametrize("name,value,reason", [
    ("sprung_mass", 0.0, "must be > 0"),
    ("unsprung_mass", -5.0, "must be > 0"),
    ("tire_stiffness", float("nan"), "must be finite"),
    ("suspension_damping", float("inf"), "must be finite"),
    ("suspension_stiffness", "stiff", "must be a number"),
    ("tire_damping", True, "must be a number"),
])
def test_bad_parameters_are_refused_with_their_name(name, value, reason):
    with pytest.raises(ParameterError, match=f"{name} {reason}"):
        QuarterCarParameters(**{name: value})


def test_bad_time_step_is_refused():
    with pytest.raises(ParameterError, match="time_step must be > 0"):
        discretize(TABLE1, 0.0)


def test_changing_parameters_keeps_the_physical_state():
    car = QuarterCar(TABLE1, 1e-3)
    for _ in range(300):
        car.step(500.0, 0.02)
    before = car.state
    car.set_parameters(OTHER)  # new Mu and ct change the internal wheel state, not x or v
    np.testing.assert_allclose(car.state, before, rtol=0, atol=1e-15)
    reference = QuarterCar(OTHER, 1e-3)
    reference._xi = (before[0], before[1], before[2], OTHER.unsprung_mass * before[3] - OTHER.tire_damping * 0.02)
    reference._road = 0.02
    car.step(500.0, 0.02)
    reference.step(500.0, 0.02)
    np.testing.assert_allclose(car.state, reference.state, atol=1e-15)
