"""A registered quartercar controller: a spring and a damper from the body to a fixed reference.

F = -stiffness * x1 - damping * x1'. With damping 0 and stiffness 2044 N/m it is the report's P controller
(the `p` preset), which its test checks. No ROS imports: the node, the offline engine and the composed
engine all drive this class the same way.
"""
from __future__ import annotations

from dataclasses import dataclass

from quartercar_common.settings import Settings, setting


@dataclass(frozen=True)
class SpringDamperParameters(Settings):
    """Each field becomes a ROS parameter of the controller node, with this unit, description and range."""

    stiffness: float = setting(2044.0, "N/m", "force per metre of body displacement x1", minimum=0.0)
    damping: float = setting(0.0, "N s/m", "force per m/s of body velocity x1'", minimum=0.0)
    output_limit: float = setting(10000.0, "N", "symmetric actuator limit", minimum=0.0, exclusive_minimum=True)


class SpringDamper:
    """A body spring and a skyhook damper in one (F = -k x1 - c x1')."""

    Parameters = SpringDamperParameters

    def __init__(self, parameters: SpringDamperParameters):
        self.parameters = parameters

    def command(self, state) -> float:
        force = -self.parameters.stiffness * state.x1 - self.parameters.damping * state.v1
        limit = self.parameters.output_limit
        return min(max(force, -limit), limit)
