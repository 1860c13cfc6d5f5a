"""Skyhook, groundhook and hybrid: the sign convention against the continuous model, semi-active clipping."""
import numpy as np
import pytest
import scipy.signal

from quartercar_analysis.offline import run_offline
from quartercar_controller.interface import State
from quartercar_controller.pid import GainError
from quartercar_controller.skyhook import (
    GroundhookController,
    GroundhookSettings,
    HybridController,
    HybridSettings,
    SkyhookController,
    SkyhookSettings,
)
from quartercar_plant.model import QuarterCarParameters, physical_state_space
from road_profile.roads import make_road, road_height


@pytest.mark.parametrize("controller,feedback", [
    (SkyhookController(SkyhookSettings(sky_damping=4000.0)), [0.0, -4000.0, 0.0, 0.0]),        # F = -c x1'
    (GroundhookController(GroundhookSettings(ground_damping=2000.0)), [0.0, 0.0, 0.0, 2000.0]),  # F = +c x2'
    (HybridController(HybridSettings(sky_damping=4000.0, ground_damping=2000.0, blend=0.25)),
     [0.0, -1000.0, 0.0, 1500.0]),
])
def test_active_hooks_are_the_continuous_velocity_feedback(controller, feedback):
    """An active hook is linear velocity feedback: the 1 kHz loop must follow lsim of A + B_F k on a smooth bump
    (within 0.5 % of the peak: the force is held for one step). A wrong sign or gain is off by tens of %."""
    params = QuarterCarParameters()
    road = make_road("bump")
    run = run_offline(params, road, controller, 3.0)
    a, b, _, _ = physical_state_space(params)
    t = run.time_s
    h = 1e-7
    x3, v3 = road_height(road, t), (road_height(road, t + h) - road_height(road, t - h)) / (2 * h)
    closed = scipy.signal.StateSpace(a + np.outer(b[:, 0], feedback), b[:, 1:], np.eye(4), np.zeros((4, 2)))
    _, y, _ = scipy.signal.lsim(closed, np.c_[x3, v3], t)
    peak = np.max(np.abs(y[:, 0]))
    assert np.max(np.abs(run.body_displacement_m - y[:, 0])) < 5e-3 * peak
    assert np.max(np.abs(run.wheel_displacement_m - y[:, 2])) < 5e-3 * peak


def test_skyhook_damps_the_body_mode_on_the_bump():
    params, road = QuarterCarParameters(), make_road("bump")
    passive = run_offline(params, road, HybridController(HybridSettings(sky_damping=0.0, ground_damping=0.0)), 3.0)
    sky = run_offline(params, road, SkyhookController(), 3.0)
    # measured: peak x1 0.0602 m passive, 0.0297 m skyhook 4000 N s/m
    assert np.max(np.abs(sky.body_displacement_m)) < 0.6 * np.max(np.abs(passive.body_displacement_m))


@pytest.mark.parametrize("v1,v2,expected", [
    (0.2, 0.1, -800.0),   # extending, body rising: -c v1 opposes x1' - x2' > 0: kept
    (0.2, 0.3, 0.0),      # compressing while the body rises: -c v1 would push energy in: soft
    (-0.2, -0.3, 0.0),
    (-0.2, 0.1, 800.0),   # compressing, body falling: kept
    (0.1, 0.1, 0.0),      # no relative motion: a damper makes no force
])
def test_semi_active_skyhook_keeps_only_dissipative_forces(v1, v2, expected):
    sky = SkyhookController(SkyhookSettings(sky_damping=4000.0, semi_active=True))
    assert sky.update(v1, v2) == pytest.approx(expected, abs=1e-12)
    assert SkyhookController(SkyhookSettings(sky_damping=4000.0)).update(v1, v2) == pytest.approx(-4000.0 * v1)


def test_semi_active_force_is_bounded_by_the_maximum_damping():
    sky = SkyhookController(SkyhookSettings(sky_damping=4000.0, semi_active=True, semi_active_max_damping=2000.0))
    assert sky.update(0.2, 0.1) == pytest.approx(-2000.0 * 0.1)     # |F| <= c_max |x1' - x2'|
    ground = GroundhookController(GroundhookSettings(ground_damping=2000.0, semi_active=True))
    assert ground.update(0.0, -0.1) == pytest.approx(-200.0)         # F = c x2' opposes x1' - x2' = +0.1
    assert ground.update(0.2, 0.1) == 0.0                            # F = +200 N would extend it further


def test_a_semi_active_run_never_feeds_energy_in():
    params, road = QuarterCarParameters(), make_road("sine")
    run = run_offline(params, road, HybridController(HybridSettings(semi_active=True)), 4.0)
    power = run.command_n * (run.body_velocity_mps - run.wheel_velocity_mps)   # W into the suspension
    assert np.max(power) <= 0.0
    assert np.min(power) < -10.0   # it does work


def test_command_reads_the_velocities_of_a_state():
    m = State(t=0.0, x1=0.01, x2=0.0, v1=0.1, v2=-0.2)
    assert HybridController(HybridSettings(sky_damping=1000.0, ground_damping=500.0, blend=0.5)).command(m) \
        == pytest.approx(0.5 * -100.0 + 0.5 * -100.0)


def test_output_limit_clamps():
    assert SkyhookController(SkyhookSettings(sky_damping=1e5, output_limit=500.0)).update(1.0, 0.0) == -500.0


@pytest.mark.parametrize("cls,changes,message", [
    (SkyhookSettings, {"sky_damping": -1.0}, "sky_damping must be a finite number >= 0 N s/m, got -1.0"),
    (GroundhookSettings, {"ground_damping": float("nan")},
     "ground_damping must be a finite number >= 0 N s/m, got nan"),
    (HybridSettings, {"blend": 1.5}, "blend must be in [0, 1]"),
    (SkyhookSettings, {"semi_active": "yes"}, "semi_active must be true or false"),
    (SkyhookSettings, {"output_limit": 0.0}, "output_limit must be > 0"),
    (HybridSettings, {"semi_active_max_damping": float("inf")}, "semi_active_max_damping must be a finite number >= 0"),
])
def test_bad_settings_are_refused_with_their_name(cls, changes, message):
    with pytest.raises(GainError, match=message.replace("[", r"\[").replace("]", r"\]")):
        cls(**changes)
