"""The foreground's difference image equals its numpy definition on random frames."""

import numpy as np

from cyclic_motion.tracking.foreground import ForegroundModel


def test_difference_image_is_the_largest_channel_difference():
    rng = np.random.default_rng(2)

    class Source:
        def __init__(self, frames):
            self.frames = frames

        def background_sample(self):
            return self.frames

    for frames in (rng.integers(0, 256, (5, 24, 32, 3), dtype=np.uint8),            # colour
                   rng.integers(0, 256, (5, 24, 32), dtype=np.uint8)):             # grey
        fg = ForegroundModel(Source(frames), shadows=False)
        frame = frames[3]
        want = np.abs(frame.astype(np.float32) - fg.background)
        want = want.max(axis=2) if want.ndim == 3 else want
        np.testing.assert_array_equal(fg._difference(frame), want / 255.0)
        assert 0 < fg._difference(frame).mean() < 1
