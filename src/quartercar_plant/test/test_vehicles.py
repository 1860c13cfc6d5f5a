"""Half and full car against independent references: two quarter cars, the textbook half-car
equations, scipy lsim and ZOH theory, statics, and the full car against the half car."""
import numpy as np
import pytest
import scipy.signal

from quartercar_plant.model import ParameterError, QuarterCar, QuarterCarParameters
from quartercar_plant.model import continuous_state_space as quarter_state_space
from quartercar_plant.vehicles import (
    CORNERS,
    CornerVehicle,
    ModelSettings,
    VehicleParameters,
    VehiclePlant,
    WheelbaseDelay,
    continuous_state_space,
    corner_layout,
    quarter_layout,
    static_tire_loads,
)

BAJA = VehicleParameters()
G = 9.80665


def road_samples(t):
    """A step, a ramp and a sine, as in the quarter car's tests."""
    return (0.05 * (t >= 0.3) + np.clip((t - 0.8) / 0.4, 0, 1) * 0.03
            + 0.02 * np.sin(2 * np.pi * 3.0 * t) * (t >= 1.5))


def run_vehicle(plant, forces, tracks):
    """forces (steps, corners), tracks (steps + 1, tracks) -> joint positions per step."""
    plant.reset(tracks[0])
    out = [plant.joint_state()[0]]
    for k in range(len(forces)):
        plant.step(forces[k], tracks[k + 1])
        out.append(plant.joint_state()[0])
    return np.array(out)


def run_quarter(params, road, force):
    car = QuarterCar(params, 1e-3)
    car.reset(road[0])
    out = [car.state]
    for k in range(len(force)):
        car.step(force[k], road[k + 1])
        out.append(car.state)
    return np.array(out)


def test_one_corner_is_the_quarter_car():
    params = QuarterCarParameters(sprung_mass=250.0, unsprung_mass=35.0, tire_damping=300.0)
    t = np.arange(0.0, 2.0, 1e-3)
    road = road_samples(t)
    force = np.sin(7 * t[:-1]) * 300.0
    vehicle = CornerVehicle(quarter_layout(params), 1e-3)
    vehicle.reset([road[0]])
    states = [[*vehicle.body_position, *vehicle.body_velocity, *vehicle.wheel_displacement, *vehicle.wheel_velocity]]
    for k in range(len(force)):
        vehicle.step([force[k]], [road[k + 1]])
        states.append([*vehicle.body_position, *vehicle.body_velocity, *vehicle.wheel_displacement,
                       *vehicle.wheel_velocity])
    np.testing.assert_allclose(np.array(states)[:, [0, 1, 2, 3]], run_quarter(params, road, force), atol=1e-12)
    a_multi, b_multi = continuous_state_space(quarter_layout(params))
    a_quarter, b_quarter = quarter_state_space(params)
    np.testing.assert_allclose(a_multi, a_quarter, rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(b_multi, b_quarter, rtol=1e-14, atol=1e-12)


def decoupled(params=BAJA):
    """The same vehicle with pitch_inertia = body_mass a b: front and rear no longer interact."""
    return params.replace(pitch_inertia=params.body_mass * params.front_axle_distance * params.rear_axle_distance)


def test_half_car_with_decoupling_inertia_is_two_quarter_cars():
    params = decoupled()
    t = np.arange(0.0, 3.0, 1e-3)
    road = road_samples(t)
    forces = np.column_stack([np.full(t.size - 1, 150.0), np.cos(5 * t[:-1]) * 200.0])
    half = run_vehicle(VehiclePlant("half", params, 1e-3, vehicle_speed=0.0), forces, road[:, None])
    # joint order: heave, pitch, body_front, body_rear, wheel_front, wheel_rear
    front = run_quarter(params.quarter_car("front"), road, forces[:, 0])
    rear = run_quarter(params.quarter_car("rear"), road, forces[:, 1])
    assert params.quarter_car("front").sprung_mass == pytest.approx(0.5 * 207.0 * 0.962 / 1.778)
    np.testing.assert_allclose(half[:, 2], front[:, 0], atol=1e-12)
    np.testing.assert_allclose(half[:, 4], front[:, 2], atol=1e-12)
    np.testing.assert_allclose(half[:, 3], rear[:, 0], atol=1e-12)
    np.testing.assert_allclose(half[:, 5], rear[:, 2], atol=1e-12)
    assert np.max(np.abs(half[:, 1])) > 1e-3   # the body does pitch: the axles move differently


def test_rear_wheel_sees_the_front_road_wheelbase_over_speed_later():
    params = decoupled()
    speed = params.wheelbase / 0.25          # 250 steps of delay
    t = np.arange(0.0, 2.0, 1e-3)
    road = road_samples(t)
    forces = np.zeros((t.size - 1, 2))
    plant = VehiclePlant("half", params, 1e-3, vehicle_speed=speed)
    half = run_vehicle(plant, forces, road[:, None])
    delayed = np.concatenate([np.full(250, road[0]), road[:-250]])
    front = run_quarter(params.quarter_car("front"), road, forces[:, 0])
    rear = run_quarter(params.quarter_car("rear"), delayed, forces[:, 1])
    np.testing.assert_allclose(half[:, 2], front[:, 0], atol=1e-12)
    np.testing.assert_allclose(half[:, 3], rear[:, 0], atol=1e-12)
    np.testing.assert_allclose(plant.road_heights, [road[-1], delayed[-1]], atol=0)


def test_fractional_delay_interpolates_the_road_samples():
    dt, delay = 1e-3, 0.0123456
    delay_line = WheelbaseDelay(CORNERS["half"], ("",), delay, dt)
    t = np.arange(0.0, 0.2, dt)
    road = np.sin(40 * t) + t
    got = [delay_line.reset([road[0]])]
    got += [delay_line.advance([h]) for h in road[1:]]
    got = np.array(got)
    np.testing.assert_array_equal(got[:, 0], road)
    np.testing.assert_allclose(got[:, 1], np.interp(t - delay, t, road, left=road[0]), atol=1e-15)


def half_car_textbook(params):
    """The half car written out by hand in physical coordinates [z, theta, zf, zr, z', theta', zf', zr'],
    input [Ff, Fr, rf, rr, rf', rr'] (pitch positive nose down, so the front mount is z - a theta)."""
    m, i = params.body_mass / 2, params.pitch_inertia / 2
    a, b = params.front_axle_distance, params.rear_axle_distance
    kf, cf, ktf, ctf, mf = (params.front_suspension_stiffness, params.front_suspension_damping,
                            params.front_tire_stiffness, params.front_tire_damping, params.front_unsprung_mass)
    kr, cr, ktr, ctr, mr = (params.rear_suspension_stiffness, params.rear_suspension_damping,
                            params.rear_tire_stiffness, params.rear_tire_damping, params.rear_unsprung_mass)
    A = np.zeros((8, 8))
    B = np.zeros((8, 6))
    A[0:4, 4:8] = np.eye(4)
    # m z'' = -kf (z - a th - zf) - cf (...) - kr (z + b th - zr) - cr (...) + Ff + Fr
    A[4] = np.array([-(kf + kr), kf * a - kr * b, kf, kr, -(cf + cr), cf * a - cr * b, cf, cr]) / m
    B[4, :2] = np.array([1.0, 1.0]) / m
    # i th'' = a [kf (z - a th - zf) + cf (...) - Ff] - b [kr (z + b th - zr) + cr (...) - Fr]
    A[5] = np.array([a * kf - b * kr, -(a * a * kf + b * b * kr), -a * kf, b * kr,
                     a * cf - b * cr, -(a * a * cf + b * b * cr), -a * cf, b * cr]) / i
    B[5, :2] = np.array([-a, b]) / i
    # mf zf'' = kf (z - a th - zf) + cf (...) - Ff - ktf (zf - rf) - ctf (zf' - rf')
    A[6] = np.array([kf, -a * kf, -(kf + ktf), 0.0, cf, -a * cf, -(cf + ctf), 0.0]) / mf
    B[6] = np.array([-1.0, 0.0, ktf, 0.0, ctf, 0.0]) / mf
    A[7] = np.array([kr, b * kr, 0.0, -(kr + ktr), cr, b * cr, 0.0, -(cr + ctr)]) / mr
    B[7] = np.array([0.0, -1.0, 0.0, ktr, 0.0, ctr]) / mr
    return A, B


@pytest.mark.parametrize("params", [BAJA, BAJA.replace(pitch_inertia=60.0, rear_tire_damping=400.0)])
def test_absorbed_realization_matches_the_textbook_half_car(params):
    a_txt, b_txt = half_car_textbook(params)
    a_ours, b_ours = continuous_state_space(corner_layout("half", params))
    # ours: xi = [z, th, z', th', zf, zr, pf, pr]; the positions z, th, zf, zr are comparable
    ours_rows, txt_rows = [0, 1, 4, 5], [0, 1, 2, 3]
    for w in np.logspace(-1, 3, 25):
        s = 1j * w
        for road in (0, 1):
            textbook = np.linalg.solve(s * np.eye(8) - a_txt, b_txt[:, 2 + road] + s * b_txt[:, 4 + road])[txt_rows]
            ours = np.linalg.solve(s * np.eye(8) - a_ours, b_ours[:, 2 + road])[ours_rows]
            np.testing.assert_allclose(ours, textbook, rtol=1e-9)
        force_txt = np.linalg.solve(s * np.eye(8) - a_txt, b_txt[:, 0])[txt_rows]
        force_ours = np.linalg.solve(s * np.eye(8) - a_ours, b_ours[:, 0])[ours_rows]
        np.testing.assert_allclose(force_ours, force_txt, rtol=1e-9)


def test_half_car_road_response_equals_lsim():
    t = np.arange(0.0, 3.0, 1e-3)
    road = road_samples(t)
    forces = np.column_stack([np.full(t.size, 300.0), np.full(t.size, -200.0)])  # held: lsim is exact
    plant = VehiclePlant("half", BAJA, 1e-3, vehicle_speed=0.0)
    ours = run_vehicle(plant, forces[:-1], road[:, None])
    a, b = continuous_state_space(corner_layout("half", BAJA))
    c = np.zeros((4, 8))
    c[[0, 1, 2, 3], [0, 1, 4, 5]] = 1.0
    u = np.column_stack([forces, road, road])
    _, y, _ = scipy.signal.lsim((a, b, c, np.zeros((4, 4))), u, t)
    np.testing.assert_allclose(ours[:, [0, 1, 4, 5]], y, atol=1e-9)


def test_full_car_force_path_equals_zoh_discretization():
    layout = corner_layout("full", BAJA)
    a, b = continuous_state_space(layout)
    phi, gamma, *_ = scipy.signal.cont2discrete((a, b[:, :4], np.eye(14), np.zeros((14, 4))), 1e-3, method="zoh")
    rng = np.random.default_rng(3)
    forces = rng.normal(0.0, 300.0, (1500, 4))
    car = CornerVehicle(layout, 1e-3)
    x = np.zeros(14)
    for f in forces:
        car.step(f, np.zeros(4))
        x = phi @ x + gamma @ f
    np.testing.assert_allclose(car.body_position, x[:3], atol=1e-12)
    np.testing.assert_allclose(car.wheel_displacement, x[6:10], atol=1e-12)


def test_actuators_carrying_the_body_weight_lift_it_by_its_static_sag():
    # With each corner's actuator pushing with that corner's static share of the body weight, the
    # springs carry nothing: each corner rises by its static spring deflection, the wheels stay.
    loads = np.array([BAJA.quarter_car(c.split("_")[0]).sprung_mass * G for c in CORNERS["full"]])
    car = CornerVehicle(corner_layout("full", BAJA), 1e-3)
    for _ in range(30000):
        car.step(loads, np.zeros(4))
    sag_front = 207.0 * 0.962 / 1.778 / 2 * G / 4800.0
    sag_rear = 207.0 * 0.816 / 1.778 / 2 * G / 7600.0
    np.testing.assert_allclose(car.corner_displacement, [sag_front, sag_front, sag_rear, sag_rear], atol=1e-9)
    np.testing.assert_allclose(car.wheel_displacement, 0.0, atol=1e-9)
    np.testing.assert_allclose(car.body_position[1], (sag_rear - sag_front) / 1.778, atol=1e-9)  # nose down > 0
    np.testing.assert_allclose(car.body_acceleration(), 0.0, atol=1e-8)
    np.testing.assert_allclose(static_tire_loads("full", BAJA).sum(), (207.0 + 4 * 15.0) * G, rtol=1e-12)


def test_uneven_ground_start_is_at_rest():
    car = CornerVehicle(corner_layout("full", BAJA), 1e-3)
    roads = np.array([0.02, -0.01, 0.0, 0.03])
    car.reset(roads)
    np.testing.assert_allclose(car.body_acceleration(), 0.0, atol=1e-9)
    before = car.corner_displacement
    for _ in range(2000):
        car.step(np.zeros(4), roads)
    np.testing.assert_allclose(car.corner_displacement, before, atol=1e-12)
    assert car.body_position[2] != 0.0   # the left side stands higher on average: the body rolls


@pytest.mark.parametrize("speed", [0.0, 7.3])
def test_full_car_with_equal_tracks_is_the_half_car(speed):
    t = np.arange(0.0, 2.0, 1e-3)
    road = road_samples(t)
    rng = np.random.default_rng(5)
    half_forces = rng.normal(0.0, 200.0, (t.size - 1, 2))
    full_forces = half_forces[:, [0, 0, 1, 1]]
    half = VehiclePlant("half", BAJA, 1e-3, speed)
    full = VehiclePlant("full", BAJA, 1e-3, speed)
    half.reset([road[0]])
    full.reset([road[0], road[0]])
    for k in range(t.size - 1):
        half.step(half_forces[k], [road[k + 1]])
        full.step(full_forces[k], [road[k + 1], road[k + 1]])
        np.testing.assert_allclose(full.car.body_position[:2], half.car.body_position, atol=1e-12)
    np.testing.assert_allclose(full.car.wheel_displacement, half.car.wheel_displacement[[0, 0, 1, 1]], atol=1e-12)
    assert abs(full.car.body_position[2]) < 1e-12


def test_one_sided_bump_rolls_the_body_left_up():
    full = VehiclePlant("full", BAJA, 1e-3, 10.0)
    full.reset([0.0, 0.0])
    for _ in range(100):
        full.step(np.zeros(4), [0.05, 0.0])
    roll = full.car.body_position[2]
    names = full.joint_names()
    assert names[:3] == ["body_heave", "body_pitch", "body_roll"] and names[3] == "body_front_left"
    assert roll > 0.0                      # REP 103: positive roll lifts the left side
    assert full.road_heights == [0.05, 0.0, 0.0, 0.0]   # the rear wheels have not reached it at 0.1 s


def test_bad_vehicle_settings_are_refused_with_their_name():
    with pytest.raises(ParameterError, match="pitch_inertia must be > 0"):
        VehicleParameters(pitch_inertia=0.0)
    with pytest.raises(ParameterError, match="front_track_width must be finite"):
        VehicleParameters(front_track_width=float("inf"))
    with pytest.raises(ParameterError, match="model must be one of quarter, half, full"):
        ModelSettings(model="bicycle")
    with pytest.raises(ParameterError, match="vehicle_speed must be a finite number >= 0"):
        ModelSettings(vehicle_speed=-1.0)


def test_changing_parameters_keeps_the_physical_state():
    plant = VehiclePlant("full", BAJA, 1e-3, 5.0)
    for _ in range(200):
        plant.step([100.0, -50.0, 20.0, 0.0], [0.01, 0.02])
    before = plant.joint_state()[:2]
    plant.set_parameters(BAJA.replace(front_unsprung_mass=20.0, rear_tire_damping=500.0, roll_inertia=40.0))
    np.testing.assert_allclose(np.array(plant.joint_state()[:2]), np.array(before), atol=1e-14)
    with pytest.raises(ParameterError, match="wheelbase delay"):
        plant.set_parameters(BAJA.replace(front_axle_distance=1.0))
