"""Skyhook, groundhook and their hybrid blend: velocity feedback controllers (no ROS imports).

Sign convention (the plant's): +F pushes the body up and the wheel down.
- skyhook: a damper from the body to a fixed "sky", F = -c_sky x1'
- groundhook: a damper from the wheel to the ground; the wheel feels -F, so F = +c_ground x2'
- hybrid: F = alpha (-c_sky x1') + (1 - alpha) (c_ground x2'), alpha = blend in [0, 1]

Active (the default) applies that force as is. semi_active=true models a controllable
damper between the masses instead: it can only dissipate, so a force is kept only when
it opposes the relative velocity (F (x1' - x2') < 0) and is 0 otherwise (the classic
on-off clipping); semi_active_max_damping > 0 also bounds |F| <= c_max |x1' - x2'|.
"""
from __future__ import annotations

from dataclasses import dataclass

from quartercar_common.settings import POSITIVE, Settings, setting
from quartercar_controller.interface import State
from quartercar_controller.pid import GainError

NONNEGATIVE = {"minimum": 0.0}


@dataclass(frozen=True)
class DamperOptions(Settings):
    """Options every hook controller shares."""

    error = GainError
    semi_active: bool = setting(False, "", "clip to what a controllable damper can do")
    semi_active_max_damping: float = setting(0.0, "N s/m", "semi-active only: |F| <= this |x1' - x2'|; 0 = no bound",
                                             **NONNEGATIVE)
    output_limit: float = setting(10000.0, "N", "symmetric actuator limit", **POSITIVE)


@dataclass(frozen=True)
class SkyhookSettings(DamperOptions):
    sky_damping: float = setting(4000.0, "N s/m", "about 0.86 of the body mode's critical damping 2 sqrt(ks Mb)",
                                 **NONNEGATIVE)


@dataclass(frozen=True)
class GroundhookSettings(DamperOptions):
    ground_damping: float = setting(2000.0, "N s/m", "about 0.3 of the wheel mode's critical damping "
                                    "2 sqrt((ks+kt) Mu)", **NONNEGATIVE)


@dataclass(frozen=True)
class HybridSettings(DamperOptions):
    sky_damping: float = setting(4000.0, "N s/m", "skyhook damping c_sky", **NONNEGATIVE)
    ground_damping: float = setting(2000.0, "N s/m", "groundhook damping c_ground", **NONNEGATIVE)
    blend: float = setting(0.5, "", "alpha: 1 is pure skyhook, 0 pure groundhook", minimum=0.0, maximum=1.0)


def realizable(force: float, relative_velocity: float, options: DamperOptions) -> float:
    """The force the actuator applies: clipped to a damper's reach if semi-active, then to the limit."""
    if options.semi_active:
        if force * relative_velocity >= 0.0:
            force = 0.0  # would feed energy in (or no relative motion to damp): the damper goes soft
        elif options.semi_active_max_damping > 0.0:
            bound = options.semi_active_max_damping * abs(relative_velocity)
            force = min(max(force, -bound), bound)
    return min(max(force, -options.output_limit), options.output_limit)


class HybridController:
    """alpha skyhook + (1 - alpha) groundhook; stateless, so a switch into it needs no tracking."""

    Parameters = HybridSettings

    @staticmethod
    def label(settings: HybridSettings) -> str:
        return f"hybrid {settings.blend:g} sky + {1.0 - settings.blend:g} ground"

    def __init__(self, settings: HybridSettings | None = None):
        self.settings = settings or HybridSettings()

    def desired_force(self, body_velocity: float, wheel_velocity: float) -> float:
        s = self.settings
        return s.blend * (-s.sky_damping * body_velocity) + (1.0 - s.blend) * (s.ground_damping * wheel_velocity)

    def update(self, body_velocity: float, wheel_velocity: float) -> float:
        """Force in N from the body velocity x1' and the wheel velocity x2' (m/s)."""
        return realizable(self.desired_force(body_velocity, wheel_velocity), body_velocity - wheel_velocity,
                          self.settings)

    def command(self, state: State) -> float:
        return self.update(state.v1, state.v2)


class SkyhookController(HybridController):
    """F = -c_sky x1' (semi-active: only while it opposes x1' - x2')."""

    Parameters = SkyhookSettings

    @staticmethod
    def label(settings: SkyhookSettings) -> str:
        return f"skyhook {settings.sky_damping:g} N s/m"

    def __init__(self, settings: SkyhookSettings | None = None):
        super().__init__(settings or SkyhookSettings())

    def desired_force(self, body_velocity: float, wheel_velocity: float) -> float:
        return -self.settings.sky_damping * body_velocity


class GroundhookController(HybridController):
    """F = +c_ground x2' (semi-active: only while it opposes x1' - x2')."""

    Parameters = GroundhookSettings

    @staticmethod
    def label(settings: GroundhookSettings) -> str:
        return f"groundhook {settings.ground_damping:g} N s/m"

    def __init__(self, settings: GroundhookSettings | None = None):
        super().__init__(settings or GroundhookSettings())

    def desired_force(self, body_velocity: float, wheel_velocity: float) -> float:
        return self.settings.ground_damping * wheel_velocity
