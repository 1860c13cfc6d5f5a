"""The road ahead, as a preview sensor (a camera, a lidar) reports it: no ROS imports.

At step k (time k dt) the preview is the road's heights at (k + i) dt, i = 0 .. n with n = round(preview_time /
dt): the same heights the road node sends one by one, from the same blocks of steps (sampling.BlockSampler's
alignment), so a previewed height is the sample the plant will use, bit for bit. Options a real sensor needs:

- preview_delay: the heights are those the sensor saw preview_delay ago, so it sees no further than
  (k - d + n) dt; the heights beyond are held at the last one seen (d = round(preview_delay / dt));
- preview_noise_std: zero-mean Gaussian noise on every height of every preview, drawn from a generator seeded
  with (preview_seed, k), so a preview is the same whoever asks for it and in whatever order (the node, the
  offline engine).

Before the run's first step (k < 0: a rear wheel's preview, its track's a wheelbase delay late, at the start) the
preview is the first step's moved back (moved_preview), its first height held: the car stood on it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import Settings, setting
from road_profile.roads import ProfileError
from road_profile.sampling import BLOCK_STEPS


@dataclass(frozen=True)
class PreviewTime(Settings):
    """How far ahead the road is seen: declared by the road node and by a controller that uses the preview, by the
    same name, so one --set reaches both."""

    error = ProfileError
    preview_time: float = setting(0.0, "s", "road ahead previewed on /road/preview; 0 = none", minimum=0.0,
                                  maximum=5.0, read_only=True)


@dataclass(frozen=True)
class PreviewSettings(PreviewTime):
    """The road node's preview sensor."""

    preview_delay: float = setting(0.0, "s", "age of the preview: the heights seen that long ago", minimum=0.0,
                                   maximum=1.0, read_only=True)
    preview_noise_std: float = setting(0.0, "m", "Gaussian noise on each previewed height", minimum=0.0,
                                       read_only=True)
    preview_seed: int = setting(0, "", "seeds the preview noise", minimum=0, read_only=True)


def preview_steps(seconds: float, time_step: float) -> int:
    """The number of steps of `time_step` in `seconds` (rounded): a preview holds that many heights plus one."""
    return int(round(float(seconds) / float(time_step)))


class RoadPreview:
    """heights(step) -> the preview at that step, a tuple of n + 1 heights (m), spaced time_step_ns apart."""

    def __init__(self, heights: Callable[[np.ndarray], np.ndarray], time_step_ns: int,
                 settings: PreviewSettings | None = None):
        self.settings = settings or PreviewSettings()
        self.heights_of = heights
        self.time_step_ns = int(time_step_ns)
        dt = self.time_step_ns * 1e-9
        self.steps = preview_steps(self.settings.preview_time, dt)
        self.delay_steps = preview_steps(self.settings.preview_delay, dt)
        self._blocks: dict[int, np.ndarray] = {}
        self._offsets = np.arange(self.steps + 1)

    @property
    def active(self) -> bool:
        return self.steps > 0

    def _block(self, block: int) -> np.ndarray:
        values = self._blocks.get(block)
        if values is None:
            steps = np.arange(block * BLOCK_STEPS, (block + 1) * BLOCK_STEPS, dtype=np.int64)
            values = self._blocks[block] = np.asarray(self.heights_of(steps * self.time_step_ns * 1e-9), dtype=float)
            for old in [b for b in self._blocks if b < block - 1]:
                del self._blocks[old]  # the window only moves forward (a new run resets)
        return values

    def reset(self) -> None:
        self._blocks.clear()

    def heights(self, step: int) -> tuple[float, ...]:
        if step < 0:
            return moved_preview(self.heights(0), step)
        seen = np.maximum(np.minimum(step + self._offsets, step - self.delay_steps + self.steps), 0)
        first, last = int(seen[0]) // BLOCK_STEPS, int(seen[-1]) // BLOCK_STEPS
        grid = np.concatenate([self._block(b) for b in range(first, last + 1)])
        out = grid[seen - first * BLOCK_STEPS]
        std = self.settings.preview_noise_std
        if std > 0:
            out = out + std * np.random.default_rng((self.settings.preview_seed, int(step))).standard_normal(out.size)
        return tuple(out.tolist())


def moved_preview(heights: tuple, steps: int) -> tuple:
    """A preview moved on by `steps` (> 0: the heights it passed dropped, so it is that much shorter, at least its
    last height; < 0: moved back, its first height held in front, as long as it was)."""
    if steps >= 0:
        return heights[steps:] if steps < len(heights) else heights[-1:]
    back = min(-steps, len(heights))
    return heights[:1] * back + heights[:len(heights) - back]


def resample_preview(heights, time_step: float, period: float, seconds: float) -> tuple:
    """Heights spaced `time_step` apart -> spaced `period` apart over `seconds` (n + 1 of them): the same samples
    when the period is a whole number of steps, else linear between them; beyond the given ones, the last held."""
    count = preview_steps(seconds, period) + 1
    ratio = period / time_step
    if abs(ratio - round(ratio)) < 1e-9:
        picked = list(heights[::int(round(ratio))][:count])
    else:
        given = np.asarray(heights, dtype=float)
        picked = np.interp(np.arange(count) * ratio, np.arange(given.size), given).tolist()
    return tuple(picked + picked[-1:] * (count - len(picked))) if picked else ()
