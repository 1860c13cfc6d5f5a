"""What the plant's sensors report: whole-step delay and Gaussian noise (no ROS imports).

Off by default: the published state and IMU are the exact state. On, the measurement
published at t_k is the sample taken at t_{k-d} (d = sensor_delay_steps; before the run
has d samples, the first one is repeated), each sample with independent zero-mean
Gaussian noise of the given standard deviations, drawn from a generator seeded with
sensor_seed, so a run is reproducible. The applied-force readback (effort) is not a
sensor and stays exact.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import Settings, setting
from quartercar_plant.actuator import ActuatorSettings


@dataclass(frozen=True)
class SensorSettings(Settings):
    sensor_delay_steps: int = setting(0, "", "whole plant steps between sampling and publishing", minimum=0,
                                      read_only=True)
    sensor_position_noise_std: float = setting(0.0, "m", "noise on x1 and x2", minimum=0.0, read_only=True)
    sensor_velocity_noise_std: float = setting(0.0, "m/s", "noise on x1' and x2'", minimum=0.0, read_only=True)
    sensor_acceleration_noise_std: float = setting(0.0, "m/s^2", "noise on the IMU's body acceleration",
                                                   minimum=0.0, read_only=True)
    sensor_seed: int = setting(0, "", "seeds the noise generator", minimum=0, read_only=True)

    @property
    def active(self) -> bool:
        return bool(self.sensor_delay_steps or self.sensor_position_noise_std or self.sensor_velocity_noise_std
                    or self.sensor_acceleration_noise_std)


class Sensors:
    """measure(x1, v1, x2, v2, a1) once per step -> the (x1, v1, x2, v2, a1) to publish."""

    def __init__(self, settings: SensorSettings | None = None):
        self.settings = settings or SensorSettings()
        s = self.settings
        self._std = np.array([s.sensor_position_noise_std, s.sensor_velocity_noise_std, s.sensor_position_noise_std,
                              s.sensor_velocity_noise_std, s.sensor_acceleration_noise_std])
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.settings.sensor_seed)
        self._samples: deque[np.ndarray] = deque(maxlen=self.settings.sensor_delay_steps + 1)

    def measure(self, x1: float, v1: float, x2: float, v2: float, body_acceleration: float) -> tuple[float, ...]:
        sample = np.array([x1, v1, x2, v2, body_acceleration]) + self._std * self._rng.standard_normal(5)
        if not self._samples:  # no history yet: the first sample stands for the ones before it
            self._samples.extend([sample] * self._samples.maxlen)
        else:
            self._samples.append(sample)
        return tuple(float(v) for v in self._samples[0])


def publishes_true_state(plant_parameters: dict) -> bool:
    """Whether a plant with these parameters also publishes its exact state (/plant/true_joint_states):
    it does whenever what it publishes as measured, or the force it reports, is not the truth."""
    def pick(cls):
        return cls(**{k: v for k, v in plant_parameters.items() if k in cls.names()})
    return pick(SensorSettings).active or pick(ActuatorSettings).active
