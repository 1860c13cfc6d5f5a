"""The block sampler gives the road of every step, whichever step is asked first."""
import numpy as np

from road_profile.roads import make_road, road_height
from road_profile.sampling import BlockSampler


def test_blocks_match_the_road_at_every_step_in_any_order():
    settings = make_road("iso8608", road_class="C", seed=3)
    sampler = BlockSampler(lambda t: road_height(settings, t), 1_000_000, block_steps=100)
    steps = [250, 0, 99, 100, 1234, 5, 101]  # across and within blocks, out of order
    expected = [float(road_height(settings, k * 1e-3)) for k in steps]
    np.testing.assert_allclose([sampler.height(k) for k in steps], expected, rtol=0, atol=1e-12)


def test_reset_evaluates_the_new_road():
    heights = {"amplitude": 1.0}
    sampler = BlockSampler(lambda t: heights["amplitude"] * np.asarray(t), 1_000_000, block_steps=10)
    assert sampler.height(3) == 0.003
    heights["amplitude"] = 2.0
    assert sampler.height(4) == 0.004  # same block: cached
    sampler.reset()
    assert sampler.height(4) == 0.008
