"""The controller interface: a plain dataclass's metadata is validated like our settings, the registry
names what it has, and hosting adds only the optional members' defaults."""
import dataclasses
from dataclasses import dataclass, field

import pytest

from quartercar_common.settings import SettingError
from quartercar_controller import interface
from quartercar_controller.interface import ControllerNotFound, Hosted, State
from quartercar_controller.pid import PidController, PidSettings


@dataclass(frozen=True)
class SpringParameters:
    gain: float = field(default=3000.0, metadata={"unit": "N/m", "description": "deflection gain",
                                                  "range": (0.0, 1e6)})
    label: str = "spring"


class Spring:
    Parameters = SpringParameters

    def __init__(self, parameters):
        self.parameters = parameters

    def command(self, state) -> float:
        return -self.parameters.gain * state.suspension_travel


def test_a_plain_dataclass_gets_its_specs_from_the_metadata():
    gain, label = interface.parameter_specs(Spring)
    assert (gain.name, gain.type, gain.default, gain.unit, gain.minimum, gain.maximum) == \
        ("gain", float, 3000.0, "N/m", 0.0, 1e6)
    assert gain.rule() == "[0, 1e+06]" and (label.type, label.default) == (str, "spring")


@pytest.mark.parametrize("value,message", [
    (-1.0, "gain must be in [0, 1e+06], got -1.0"),
    (2e6, "gain must be in [0, 1e+06], got 2000000.0"),
    ("stiff", "gain must be a finite number in [0, 1e+06], got 'stiff'"),
])
def test_a_plain_dataclass_is_checked_by_the_one_validator(value, message):
    with pytest.raises(SettingError) as refused:
        interface.make_parameters(Spring, {"gain": value})
    assert str(refused.value) == message


def test_values_that_name_no_field_are_left_to_other_nodes():
    parameters = interface.make_parameters(Spring, {"gain": 12.0, "kp": 5.0})
    assert parameters == SpringParameters(gain=12.0)


def test_hosted_defaults_standby_to_command_and_set_parameters_to_a_new_instance():
    hosted = Hosted(Spring, SpringParameters(), control_period=1e-3)
    state = State(t=0.0, x1=0.02, x2=0.005)
    assert hosted.needs_road is False
    assert hosted.command(state) == pytest.approx(-3000.0 * 0.015)
    assert hosted.standby(state, 123.0) == hosted.command(state)
    hosted.set_parameters(SpringParameters(gain=100.0))
    assert hosted.command(state) == pytest.approx(-1.5)


def test_state_properties_are_the_usual_differences():
    state = State(t=1.0, x1=0.03, x2=0.01, v1=0.2, v2=-0.1, x3=0.02)
    assert (state.suspension_travel, state.relative_velocity, state.tire_deflection) == \
        pytest.approx((0.02, 0.3, -0.01))


def test_the_registry_has_ours_and_names_them_when_a_name_is_unknown():
    assert {"passive", "p", "pi", "pid", "skyhook", "groundhook", "hybrid", "lqr"} <= set(interface.registered())
    assert interface.controller_class("pid") is PidController
    with pytest.raises(ControllerNotFound, match=r"no controller 'pdi' is registered .*registered: .*pid"):
        interface.controller_class("pdi")


def test_host_gives_the_preset_its_defaults_and_the_values_it_names():
    hosted = interface.host("pi", {"kp": 1000.0, "gain": 7.0}, 1e-3)
    assert isinstance(hosted.controller, PidController)
    assert dataclasses.asdict(hosted.controller.settings) == dataclasses.asdict(PidSettings(kp=1000.0, ki=29116.0,
                                                                                          kd=0.0))
