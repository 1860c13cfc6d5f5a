"""The road registry's rules for a road of another distribution: what it must have, and its refusals in one line."""
from dataclasses import dataclass, field

import numpy as np
import pytest

from road_profile import roads


@dataclass(frozen=True)
class RutsParameters:
    depth: float = field(default=0.01, metadata={"unit": "m", "description": "rut depth", "range": (0.0, 0.05)})
    start_time: float = 0.0


class Ruts:
    Parameters = RutsParameters

    def __init__(self, parameters):
        if parameters.start_time > 5.0:
            raise ValueError(f"start_time must be <= 5 s for ruts, got {parameters.start_time}")
        self.parameters = parameters

    def height(self, t):
        return np.where(t >= self.parameters.start_time, -self.parameters.depth, 0.0)


class NoHeight:
    Parameters = RutsParameters


@pytest.fixture
def registered(monkeypatch):
    classes = {"ruts": Ruts, "broken": NoHeight, "step": roads.road_class("step")}
    monkeypatch.setattr(roads, "road_names", lambda: tuple(sorted(classes)))
    monkeypatch.setattr(roads.registry, "load", lambda group, name, *_: classes[name])
    monkeypatch.setattr(roads.registry, "registered",
                        lambda group: {n: type("Point", (), {"value": f"x:{n}"})() for n in classes})
    return classes


def test_a_plain_dataclass_road_is_built_checked_and_evaluated(registered):
    road = roads.make_road("ruts", depth=0.02)
    np.testing.assert_array_equal(roads.road_height(road, np.array([-1.0, 0.0, 2.0])), [0.0, -0.02, -0.02])
    assert roads.road_height(road, 1.0) == -0.02                       # a scalar time gives a float
    assert roads.plateau(road) is None and roads.steady_frequency(road) is None and roads.peak_height(road) == 0.0
    assert [s.name for s in roads.road_node_specs("ruts")] == ["profile", "depth", "start_time", "mode", "time_step",
                                                              "track", "preview_time", "preview_delay",
                                                              "preview_noise_std", "preview_seed"]


@pytest.mark.parametrize("values,message", [
    ({"depth": 0.5}, "depth must be in [0, 0.05], got 0.5"),
    ({"depth": "deep"}, "depth must be a finite number in [0, 0.05], got 'deep'"),
    ({"width": 1.0}, "road 'ruts' has no parameter 'width'; its parameters: depth, start_time"),
    ({"start_time": 6.0}, "road 'ruts': start_time must be <= 5 s for ruts, got 6.0"),
])
def test_a_bad_value_is_one_line_naming_it(registered, values, message):
    with pytest.raises(roads.ProfileError) as error:
        roads.make_road("ruts", **values)
    assert str(error.value) == message


def test_a_road_without_height_or_an_unknown_name_is_refused(registered):
    with pytest.raises(TypeError, match=r"road 'broken' \(x:broken\) needs a Parameters dataclass and height\(t\)"):
        roads.make_road("broken")
    with pytest.raises(roads.RoadNotFound, match="profile must be one of broken, ruts, step, got 'gravel'"):
        roads.make_road("gravel")
