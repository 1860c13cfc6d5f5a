"""Road heights on a fixed step grid, evaluated in blocks (no ROS).

Why: a numpy call has a fixed cost that a call per step pays every step; one call per block of BLOCK_STEPS steps
shares it between them (the figures: bench/). The blocks are fixed, aligned to the step index, so a sample does
not depend on when its block was first asked for.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

BLOCK_STEPS = 100


class BlockSampler:
    """heights(times_s) evaluated at step * time_step_ns, BLOCK_STEPS steps per call."""

    def __init__(self, heights: Callable[[np.ndarray], np.ndarray], time_step_ns: int,
                 block_steps: int = BLOCK_STEPS):
        self.heights = heights
        self.time_step_ns = int(time_step_ns)
        self.block_steps = int(block_steps)
        self.reset()

    def reset(self) -> None:
        """Forget the cached block (the road changed)."""
        self._block, self._values = None, []

    def height(self, step: int) -> float:
        block, index = divmod(step, self.block_steps)
        if block != self._block:
            steps = np.arange(block * self.block_steps, (block + 1) * self.block_steps, dtype=np.int64)
            self._values = np.asarray(self.heights(steps * self.time_step_ns * 1e-9), dtype=float).tolist()
            self._block = block
        return self._values[index]
